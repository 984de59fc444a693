"""The closed-loop walk's figures (``cogait exoskeleton simulate --figures DIR``) and its stick-figure animation
(``cogait exoskeleton animate``, like the seed's Fig. 7).

- ``walk_knee.png``: the left knee over the steps, the reference walked (the gait the law adapted) and the actual
  (cf. Fig. 8, which shows the shin); the right leg stands first, so the left swings in odd steps.
- ``walk_zmp.png``: the ZMP against the walked support polygon, with the heel strikes and the rear toe's
  lift-offs.
- ``walk_shin.png``: the seed's Fig. 8 from the closed-loop walk: the left shin's absolute angle, nominal,
  patient-desired, adapted (each step's reference as walked) and actual (adaptation_figures has the same figure
  for ``adapt``, whose actual is the contact-free tracking check).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cogait.devices.exoskeleton.adaptation_figures import chain_shin, left_is_swing, pattern_shin
from cogait.devices.exoskeleton.body import foot_points
from cogait.devices.exoskeleton.channels import STEP_RECORD
from cogait.devices.exoskeleton.plant import physical_angles
from cogait.models.planar_chain import link_frames, point_position
from cogait.units import RAD_PER_DEG

_R = STEP_RECORD.ix
#: the left knee's column among the orthosis's joints when the left leg stands and when it swings
STANCE_KNEE, SWING_KNEE = 1, 4


def _timeline():
    """A figure of one axes over the walk's time."""
    fig = Figure(figsize=(9, 4))
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def knee_figure(result: dict, path: Path) -> Path:
    """``walk_knee.png`` (module docstring)."""
    fig, ax = _timeline()
    for k, step in enumerate(result["steps"]):
        rec = step.record
        t = step.start_s + rec[:, _R.t]
        col = SWING_KNEE if k % 2 == 0 else STANCE_KNEE
        actual = np.array([physical_angles(row[_R.q0:_R.q0 + 7])[col] for row in rec])
        ax.plot(t, rec[:, _R.reference_stance_hip + col] / RAD_PER_DEG, color="C0", ls="--",
                label="reference (adapted gait)" if k == 0 else None)
        ax.plot(t, actual / RAD_PER_DEG, color="C3", label="actual" if k == 0 else None)
        ax.axvline(step.start_s, color="0.8", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("left knee [deg]")
    ax.set_title("left knee over the walk (the right leg stands first; grey: heel strikes)")
    ax.legend(loc="upper right")
    return _save(fig, path)


def zmp_figure(result: dict, path: Path) -> Path:
    """``walk_zmp.png`` (module docstring): x in the walk's frame."""
    fig, ax = _timeline()
    for k, step in enumerate(result["steps"]):
        rec = step.record
        t = step.start_s + rec[:, _R.t]
        shift = step.frame_shift_m
        ax.fill_between(t, rec[:, _R.support_back] + shift, rec[:, _R.support_front] + shift, color="0.85",
                        label="support polygon" if k == 0 else None)
        ax.plot(t, rec[:, _R.zmp_x] + shift, color="C0", label="ZMP" if k == 0 else None)
        for name, style in (("toe_off", ":"),):
            for te in step.events.times(name):
                ax.axvline(te, color="C2", ls=style, lw=0.8, label="rear toe off" if k == 0 else None)
        ax.axvline(step.start_s, color="k", lw=0.6, label="heel strike" if k == 0 else None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("x [m]")
    ax.set_title("ZMP and the walked support polygon")
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)


def shin_figure(result: dict, path: Path) -> Path:
    """``walk_shin.png`` (module docstring): the walk's first step is the seed's step 1, the left leg swinging."""
    fig, ax = _timeline()
    steps = result["steps"]
    end = steps[-1].start_s + steps[-1].duration_s
    wanted = [(steps[0].gait, "nominal", ":")]
    if result["patient"] is not None:
        wanted.append((result["patient"].wants, "patient desired", "--"))
    for gait, label, style in wanted:
        t, angle = pattern_shin(gait, end, result["biped"], result["shape"])
        ax.plot(t, angle / RAD_PER_DEG, style, lw=1.2,
                label=f"{label} (D_s {gait.Ds:.3g} m, T_c {gait.Tc:.3g} s)")
    for k, step in enumerate(steps):
        rec = step.record
        t = step.start_s + rec[:, _R.t]
        left_swings = left_is_swing(k + 1)
        ax.plot(t, chain_shin(step.reference_q, left_swings) / RAD_PER_DEG, color="C2", lw=1.5,
                label="adapted (the reference walked)" if k == 0 else None)
        ax.plot(t, chain_shin(rec[:, _R.q0:_R.q0 + 7], left_swings) / RAD_PER_DEG, color="k", lw=0.8,
                label="actual" if k == 0 else None)
        ax.axvline(step.start_s, color="0.8", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("left shin's absolute angle [deg]")
    ax.set_title("the left shin over the walk (cf. the seed's Fig. 8; grey: heel strikes)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def walk_figures(result: dict, directory: Path) -> list[Path]:
    """The three figures into ``directory``."""
    return [knee_figure(result, directory / "walk_knee.png"), zmp_figure(result, directory / "walk_zmp.png"),
            shin_figure(result, directory / "walk_shin.png")]


def stick_frames(result: dict, fps: float, biped) -> list[tuple[float, np.ndarray, float]]:
    """(time [s], the points (9, 2) in the walk's frame [m]: the chain's seven joints (stance heel, stance ankle,
    stance knee, hip, hip, swing knee, swing ankle), the stance toe and the swing foot's heel and toe; the ZMP's x)
    every 1/fps s."""
    frames = []
    links = result["links"]
    feet = foot_points(biped)
    for step in result["steps"]:
        rec = step.record
        period = rec[1, _R.t] - rec[0, _R.t]
        every = max(int(round(1.0 / (fps * period))), 1)
        shift = step.frame_shift_m
        for row in rec[::every]:
            q = row[_R.q0:_R.q0 + 7]
            points = np.empty((10, 2))
            points[:7] = link_frames(q, links, step.root)[1]
            points[7] = point_position(q, links, step.root, 0, 0.0, biped.foot.length_m)
            points[8] = point_position(q, links, step.root, 6, *feet["heel"])
            points[9] = point_position(q, links, step.root, 6, *feet["toe"])
            frames.append((step.start_s + row[_R.t], points, row[_R.zmp_x] + shift))
    return frames


def animate(result: dict, biped, path: Path, fps: float = 25.0) -> Path:
    """The walk as a stick figure (GIF, or MP4 where ffmpeg is there), the ZMP a marker on the ground."""
    from matplotlib import animation

    frames = stick_frames(result, fps, biped)
    fig = Figure(figsize=(8, 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    xs = np.concatenate([f[1][:, 0] for f in frames])
    ax.set_xlim(xs.min() - 0.4, xs.max() + 0.5)
    ax.set_ylim(-0.05, 1.9)
    ax.set_aspect("equal")
    ax.axhline(0.0, color="0.4", lw=1)
    ax.set_xlabel("x [m]")
    (stance,) = ax.plot([], [], "-o", color="C0", lw=3, ms=3)
    (swing,) = ax.plot([], [], "-o", color="C1", lw=3, ms=3)
    (trunk,) = ax.plot([], [], "-", color="0.3", lw=5)
    (zmp,) = ax.plot([], [], "v", color="C3", ms=8)
    title = ax.set_title("")

    def draw(i):
        t, j, z = frames[i]
        # stick_frames' points: the stance leg from its toe over its heel up to the hip, the swing leg down to its
        # ankle, heel and toe
        stance.set_data(j[[7, 0, 1, 2, 3], 0], j[[7, 0, 1, 2, 3], 1])
        swing.set_data(j[[4, 5, 6, 8, 9, 6], 0], j[[4, 5, 6, 8, 9, 6], 1])
        up = j[3] + np.array([0.0, 0.55])
        trunk.set_data([j[3, 0], up[0]], [j[3, 1], up[1]])
        zmp.set_data([z], [0.0])
        title.set_text(f"t = {t:.2f} s")
        return stance, swing, trunk, zmp, title

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 / fps, blit=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = animation.PillowWriter(fps=fps) if path.suffix.lower() == ".gif" else animation.FFMpegWriter(fps=fps)
    anim.save(str(path), writer=writer)
    return path
