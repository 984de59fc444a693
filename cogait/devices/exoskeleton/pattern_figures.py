"""The walking pattern's figures (seed 001, Figs. 3-5): J of eq. (6) over the (x_ed, x_sd) box with the search's
path, where the legs' inverse kinematics has no solution left blank; J's surfaces over D_s and T_c with the hip's
height held at the nominal gait's (Fig. 4) and by the empirical eqs. (8)-(10) (Fig. 5); and the chosen step's ZMP
against its support polygon, with a stick figure of the pose at a few instants. Drawn on a
:class:`matplotlib.figure.Figure` with an Agg canvas: no window, no pyplot state.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.pattern import PatternShape, plan_step, step_pose
from cogait.devices.exoskeleton.pattern_search import SearchResult
from cogait.devices.exoskeleton.zmp import StepFamily, sole_point, trace

#: the J surface's grid per axis
GRID = 25
#: the surfaces' steps: D_s [m] by rows, T_c [s] by columns
SURFACE_DS, SURFACE_TC = (0.4, 0.5, 0.6), (0.8, 1.0)


def pattern_figures(ds: float, tc: float, result: SearchResult, biped: Biped, shape: PatternShape,
                    out_dir: str | Path) -> list[Path]:
    """Write ``pattern_J.png`` and ``pattern_zmp.png`` into ``out_dir`` (made if missing); their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [_surface(ds, tc, result, biped, shape, out / "pattern_J.png"),
            _surfaces(biped, replace(shape, hip_height="nominal"), out / "pattern_J_fixed_height.png"),
            _surfaces(biped, replace(shape, hip_height="empirical"), out / "pattern_J_empirical_height.png"),
            _zmp(ds, tc, result, biped, shape, out / "pattern_zmp.png")]


def surface(ds: float, tc: float, biped: Biped, shape: PatternShape, grid: int = GRID):
    """(axis [m], J [m^2] (grid, grid) indexed [x_sd, x_ed], NaN where no pattern exists) over the box."""
    axis = np.linspace(0.005, 0.5 * ds - 0.005, grid)
    j = np.full((grid, grid), np.nan)
    family = StepFamily(ds, tc, biped, shape)
    for a, x_ed in enumerate(axis):
        for b, x_sd in enumerate(axis):
            c = family.criterion(x_ed, x_sd)
            if c.feasible:
                j[b, a] = c.J
    return axis, j


def _surfaces(biped, shape, path: Path) -> Path:
    fig = Figure(figsize=(8.0, 10.0))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(SURFACE_DS), len(SURFACE_TC), squeeze=False)
    for row, ds in enumerate(SURFACE_DS):
        for col, tc in enumerate(SURFACE_TC):
            axis, j = surface(ds, tc, biped, shape)
            ax = axes[row][col]
            image = ax.pcolormesh(axis, axis, np.sqrt(j) * 1e3, shading="nearest", cmap="viridis")
            fig.colorbar(image, ax=ax, label="sqrt(J) [mm]")
            ax.set_title(f"D_s {ds:g} m, T_c {tc:g} s: {np.mean(np.isfinite(j)):.0%} has a pattern", fontsize=9)
            ax.set_xlabel("x_ed [m]")
            ax.set_ylabel("x_sd [m]")
    rule = ("H_hmax held at the nominal gait's (cf. the seed's Fig. 4)" if shape.hip_height == "nominal"
            else "H_hmax by eqs. (8)-(10) (cf. the seed's Fig. 5)")
    fig.suptitle(f"J of eq. (6) over (x_ed, x_sd), blank where the legs cannot reach\n{rule}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


def _surface(ds, tc, result, biped, shape, path: Path) -> Path:
    axis, j = surface(ds, tc, biped, shape)
    fig = Figure(figsize=(7.0, 5.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    image = ax.pcolormesh(axis, axis, np.sqrt(j) * 1e3, shading="nearest", cmap="viridis")
    fig.colorbar(image, ax=ax, label="sqrt(J): RMS distance of the ZMP from the support's centre [mm]")
    ax.plot(result.path[:, 0], result.path[:, 1], "-o", color="white", ms=2, lw=1, label="search")
    ax.plot([result.x_ed], [result.x_sd], "*", color="tab:red", ms=12, label="chosen")
    ax.set_xlabel("x_ed [m]")
    ax.set_ylabel("x_sd [m]")
    ax.set_title(f"J of eq. (6), D_s = {ds:g} m, T_c = {tc:g} s (blank: no inverse kinematics)")
    ax.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=110)
    return path


def _zmp(ds, tc, result, biped, shape, path: Path) -> Path:
    step = plan_step(ds, tc, result.x_ed, result.x_sd, biped, shape)
    samples = 360
    dt = tc / samples
    pose = step_pose(step, biped, np.arange(samples) * dt)
    z = trace(pose, biped, dt, shape.trunk_rad)
    fig = Figure(figsize=(10.0, 7.0))
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1.0, 1.3]})
    top.fill_between(z.t, z.support[:, 0], z.support[:, 1], color="tab:green", alpha=0.25, label="support polygon")
    top.plot(z.t, z.zmp_x, color="tab:red", label="ZMP")
    top.axvspan(0.0, step.double_support_s, color="grey", alpha=0.15, label="double support")
    top.set_xlabel("time in the step [s]")
    top.set_ylabel("x [m]")
    top.set_title(f"ZMP of the chosen step (x_ed {result.x_ed:.3f} m, x_sd {result.x_sd:.3f} m): least margin "
                  f"{np.min(z.margin) * 1e3:.1f} mm")
    top.legend(loc="upper left", fontsize=8)
    f = biped.foot
    for k in np.linspace(0, samples - 1, 7).astype(int):
        hip = pose.hip[k]
        bottom.plot([hip[0], hip[0]], [hip[1], hip[1] + biped.trunk.length_m], color="black", lw=2)
        for leg, colour in ((0, "tab:blue"), (1, "tab:orange")):
            knee, ankle, sole = pose.knees[k, leg], pose.ankles[k, leg], pose.soles[k, leg]
            heel = sole_point(ankle, sole, -f.heel_behind_ankle_m, biped)
            toe = sole_point(ankle, sole, f.length_m - f.heel_behind_ankle_m, biped)
            xs = [hip[0], knee[0], ankle[0], heel[0], toe[0], ankle[0]]
            zs = [hip[1], knee[1], ankle[1], heel[1], toe[1], ankle[1]]
            bottom.plot(xs, zs, color=colour, lw=1.2, label=("swing leg", "stance leg")[leg] if k == 0 else None)
        bottom.plot([z.zmp_x[k]], [0.0], "v", color="tab:red")
    bottom.axhline(0.0, color="grey", lw=0.8)
    bottom.set_aspect("equal")
    bottom.set_xlabel("x [m]")
    bottom.set_ylabel("z [m]")
    bottom.set_title("the step at seven instants (red: the ZMP)")
    bottom.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
