"""The Lokomat's fused stride kernel, private to the Lokomat package: the composition of
:mod:`cogait.devices.lokomat.composition` as one SIMD block, its lanes, its drive forms and its per-stride
profile. tests/test_fast_kernel.py checks it against the composition on whole trials."""
