"""Rigid-body dynamics kernels and drive models."""
