"""A Fig. 4-like figure of a :class:`~cogait.devices.skywalker.cam.CamDesign` (seed 002): (a) the two cubic flanks
in polar coordinates, (b) the whole cam with its lobes, then y = f(theta), df/dtheta and the pressure angle against
the cam angle. Drawn on a :class:`matplotlib.figure.Figure` with an Agg canvas: no window, no pyplot state.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cogait.devices.skywalker import cam
from cogait.devices.skywalker.cam import CamDesign
from cogait.units import DEG_PER_RAD

LOWERING_COLOUR = "tab:blue"
RAISING_COLOUR = "tab:red"


def _radial_axis(ax, design: CamDesign) -> None:
    top = design.max_radius_m * 1.05
    ax.set_rlim(0.0, top)
    ax.set_rticks([design.min_radius_m, design.max_radius_m])
    ax.set_rlabel_position(200.0)
    ax.tick_params(axis="y", labelsize=7)


def cam_figure(design: CamDesign, out_dir: str | Path, name: str = "skywalker_cam.png") -> list[Path]:
    """Write the figure as PNG into ``out_dir`` (made if missing); returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    b, d = design.flank_rad, design.lowered_dwell_rad
    lowering = np.linspace(0.0, b, 200)
    raising = np.linspace(b + d, 2.0 * b + d, 200)
    theta = np.linspace(0.0, 2.0 * np.pi, 1441)

    fig = Figure(figsize=(12.0, 7.5))
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.07, top=0.87, wspace=0.28, hspace=0.38)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(2, 3, 1, projection="polar")
    ax.plot(lowering, cam.radius(design, lowering), color=LOWERING_COLOUR, label="lowering flank")
    ax.plot(raising, cam.radius(design, raising), color=RAISING_COLOUR, label="raising flank")
    _radial_axis(ax, design)
    ax.set_title("(a) the two cubic flanks, r(θ) [m]", fontsize=10)
    ax.legend(loc="lower left", fontsize=8, bbox_to_anchor=(-0.15, -0.2))

    ax = fig.add_subplot(2, 3, 2, projection="polar")
    ax.plot(theta, cam.radius(design, theta), color="black")
    ax.fill(theta, cam.radius(design, theta), color="0.85")
    _radial_axis(ax, design)
    ax.set_title(f"(b) the cam, {design.lobes} lobes", fontsize=10)

    degrees = theta * DEG_PER_RAD
    panels = (
        ("(c) follower drop y = f(θ) [mm]", cam.f(design, theta) * 1e3),
        ("(d) df/dθ [mm/rad] (eq. 18's lever)", cam.df_dtheta(design, theta) * 1e3),
        ("(e) pressure angle [deg]", cam.pressure_angle(design, theta) * DEG_PER_RAD),
        ("(f) cam torque at full speed [N·m] (eq. 18)",
         cam.cam_torque(design, theta, design.cam_speed_rad_s)),
    )
    # the drop beside the polar panels; the lever, the pressure angle and the torque below
    axes = [fig.add_subplot(2, 3, k) for k in (3, 4, 5, 6)]
    for ax, (title, values) in zip(axes, panels, strict=True):
        ax.plot(degrees, values, color="black", linewidth=1.2)
        ax.axhline(0.0, color="0.6", linewidth=0.6)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("cam angle θ [deg]")
        ax.set_xlim(0.0, 360.0)
        ax.set_xticks(np.arange(0, 361, 60))
        ax.grid(alpha=0.3)
    fig.suptitle(f"MIT-Skywalker cam: stroke {design.stroke_m * 1e3:.0f} mm, minimum radius "
                 f"{design.min_radius_m * 1e3:.0f} mm, flanks {b * DEG_PER_RAD:.1f}° each, "
                 f"swing {design.swing_s:g} s at {design.cam_speed_rad_s:g} rad/s", fontsize=11)
    path = out / name
    fig.savefig(path, dpi=100)
    return [path]
