"""Compile cogait's numba kernels ahead of their first use, and say so: ``python -m cogait.cli.compile_ahead``.

``make`` runs this once after installing, so that on a fresh clone ``make run`` and ``make test`` do not sit
silent through the JIT (a minute or two). It runs what ``cogait demo`` runs first,
:func:`cogait.devices.lokomat.simulate.compile_kernels` (one-stride trials of every law, both settings and both
couplings), rather than calling each kernel on made-up arguments: numba compiles once per argument types,
and a call whose types differ from the real ones would compile a copy that no run ever loads. Each kernel
lands in the on-disk cache (``__pycache__``), where the demo, the CLI and the tests find it.

While numba compiles, a line per module names its kernels as each finishes, with the seconds it took. With
the caches warm nothing compiles and nothing is printed (a few seconds of loading).
"""

from __future__ import annotations

import sys
import time

from numba.core import event

HEADER = "compiling cogait's kernels (about 1-2 minutes on a fresh clone; cached in __pycache__ afterwards)..."


class Progress(event.Listener):
    """Prints, on ``out``, a line per module of the kernels numba compiles (not those it loads from the cache):
    the module's name, then each kernel and its seconds as it finishes. Kernels compiled inside another's
    compile (its callees) count in the caller's time."""

    def __init__(self, out=None):
        self.out = sys.stdout if out is None else out
        self.depth = 0
        self.started: float | None = None  # perf_counter of the first compile, None before it
        self.start = 0.0
        self.module: str | None = None  # the module of the line being written
        self.count = 0

    def on_start(self, ev) -> None:
        self.depth += 1
        if self.depth > 1:
            return
        func = ev.data["dispatcher"].py_func
        now = time.perf_counter()
        if self.started is None:
            self.started = now
            self._write(HEADER + "\n")
        if func.__module__ == self.module:
            self._write(f", {func.__name__}")
        else:
            self._write(("\n" if self.module else "") + f"  {func.__module__}: {func.__name__}")
            self.module = func.__module__
        self.start = now

    def on_end(self, ev) -> None:
        self.depth -= 1
        if self.depth == 0:
            self.count += 1
            self._write(f" {time.perf_counter() - self.start:.1f} s")

    def finish(self) -> None:
        """Close the last line and sum up, if anything compiled."""
        if self.started is not None:
            self._write(f"\ncompiled {self.count} kernels in {time.perf_counter() - self.started:.0f} s\n")

    def _write(self, text: str) -> None:
        self.out.write(text)
        self.out.flush()


def compile_ahead(out=None) -> int:
    """Compile (or load from the cache) the kernels that ``cogait demo``, the Lokomat's and the Skywalker's trials
    and the planar chain run; returns how many numba had to compile (0 when the caches were warm)."""
    progress = Progress(out)
    with event.install_listener("numba:compile", progress):
        from cogait.devices.lokomat.simulate import compile_kernels
        from cogait.devices.skywalker.config import SkywalkerConfig
        from cogait.devices.skywalker.simulate import simulate

        compile_kernels()
        simulate(SkywalkerConfig(strides=1))  # the Skywalker's stride loop and everything it calls
        _planar_chain()
        _exoskeleton_walk()
    progress.finish()
    return progress.count


def _planar_chain() -> None:
    """The planar chain's kernels on the exoskeleton's biped (the types its dynamics and tests use)."""
    import numpy as np

    from cogait.devices.exoskeleton.body import biped_chain, standing, table1_biped
    from cogait.models import planar_chain as pc

    links, q, zeros = biped_chain(table1_biped()), standing(), np.zeros(7)
    pc.forward_dynamics(q, zeros, zeros, links, 9.81)
    pc.center_of_mass(q, links, np.zeros(2))
    pc.total_energy(q, zeros, links, np.zeros(2), 9.81)
    pc.coriolis_matrix(q, zeros, links)
    pc.inverse_dynamics(q, zeros, zeros, links, np.zeros(2), 9.81)
    pc.inverse_dynamics_along(q[None], zeros[None], zeros[None], links, np.zeros(2), 9.81)


def _exoskeleton_walk() -> None:
    """The exoskeleton's compiled step, one undisturbed step under the computed-torque law (no synthesis)."""
    from cogait.devices.exoskeleton.body import table1_biped
    from cogait.devices.exoskeleton.walk import WalkRequest, walk

    walk(WalkRequest(steps=1, controller="computed_torque", disturbance=None), table1_biped())


if __name__ == "__main__":
    compile_ahead()
