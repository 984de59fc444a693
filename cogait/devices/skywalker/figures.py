"""Figures of one simulated Skywalker trial (:class:`cogait.devices.skywalker.simulate.Run`; seed 002, Figs. 6 and 9).

- ``path``: a Fig. 9-like figure, the contact point's path in the sagittal plane (x forward, z up, metres) against
  the plan over every stance (heel strike, stance, toe-off), with the stance's events (heel events at the heel, toe
  events at the toe, the plan's end at the contact point), the direction of motion, the treadmill's surface under
  the contact point and the disturbance pulses; (a) at true scale (equal aspect), (b) the same with z stretched, so
  that millimetres of error can be seen.
- ``time_series``: over the trial, (a) the contact point's error from the plan [mm], (b) the heel's and the toe's
  normal forces [N], (c) the cam torque given and asked against its limit [N m], (d) the belt's speed, its command
  and what the controller asked, against the limit [m/s], (e) hip and knee angles [deg]; the gait phases shaded,
  the events as vertical lines, the disturbance pulses as a red band along each panel's top.
- ``stick``: the leg at the first of each event (hip at the origin; thigh, shank, foot from heel to toe), with the
  treadmill's surface, the contact point and its target.

A run may end before its stride does (no heel strike after the swing), hold NaN targets (the swing has no plan) and
no disturbances; each figure draws what the run has. Figures are drawn on :class:`matplotlib.figure.Figure` with an
Agg canvas, so no window is opened and pyplot's global state is not touched.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from cogait.devices.skywalker.channels import CHANNELS, PHASES, SWING
from cogait.models import two_link as tl
from cogait.models.link_point import point_position
from cogait.models.offset_link import OFFSET_LEG
from cogait.units import DEG_PER_RAD

DPI = 120
TITLE_FONTSIZE = 10
_R = CHANNELS.ix

#: the events drawn on the path (the stance's); with the swing's cam raise, the events of the time series and the
#: stick figure
PATH_EVENTS = ("heel_strike", "heel_lift", "toe_strike", "toe_off", "stance_end")
ALL_EVENTS = (*PATH_EVENTS, "cam_raised")
EVENT_STYLE = {  # colour, marker
    "heel_strike": ("tab:red", "v"), "heel_lift": ("tab:orange", "^"), "toe_strike": ("tab:green", "s"),
    "toe_off": ("tab:purple", "D"), "stance_end": ("black", "X"), "cam_raised": ("tab:brown", "P")}
PHASE_COLOURS = {"swing": "0.88", "heel_strike": "#f4c7c3", "stance": "#c6dbef", "toe_off": "#c7e9c0"}
#: the contact point's path in each stance phase (the heel's through heel strike and stance, the toe's in toe-off)
PATH_COLOURS = {"heel_strike": "tab:red", "stance": "tab:blue", "toe_off": "tab:green"}
DISTURBANCE_COLOUR = "red"


def trial_figures(run, folder: Path, name_prefix: str = "skywalker") -> list[Path]:
    """Write ``{name_prefix}_path.png``, ``{name_prefix}_time_series.png`` and ``{name_prefix}_stick.png`` under
    ``folder`` (made if missing); returns the paths written."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{name_prefix}_" if name_prefix else ""
    paths = []
    for name, draw in (("path", _path_figure), ("time_series", _time_series_figure), ("stick", _stick_figure)):
        fig = draw(run)
        path = out / f"{stem}{name}.png"
        fig.savefig(path, dpi=DPI)
        paths.append(path)
    return paths


# ---- what a run holds ----------------------------------------------------------------------------------------

def _column(run, name: str) -> np.ndarray:
    return np.asarray(run.rows[:, getattr(_R, name)], dtype=float)


def _phases(run) -> np.ndarray:
    return np.rint(_column(run, "phase")).astype(int)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[(start, stop)) of each run of True in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0], strict=True))


def _phase_runs(run) -> list[tuple[int, int, int]]:
    """(phase, start, stop) of each run of one phase, in time order."""
    phase = _phases(run)
    if phase.size == 0:
        return []
    cuts = np.concatenate(([0], np.nonzero(np.diff(phase))[0] + 1, [phase.size]))
    return [(int(phase[a]), int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def stance_segments(run) -> list[tuple[int, int, int]]:
    """(phase, start, stop) of the runs outside the swing that have a plan (the contact point hops from the heel to
    the toe at toe-off, so each phase is its own segment)."""
    target = np.isfinite(_column(run, "target_x")) & np.isfinite(_column(run, "target_z"))
    segments = []
    for phase, a, b in _phase_runs(run):
        if phase == SWING:
            continue
        for c, d in _runs(target[a:b]):
            segments.append((phase, a + c, a + d))
    return segments


def _disturbed(run) -> np.ndarray:
    """Per row: whether a disturbance torque acts (hip or knee)."""
    return (_column(run, "hip_disturbance") != 0.0) | (_column(run, "knee_disturbance") != 0.0)


def _event_times(run, name: str) -> np.ndarray:
    """The times [s] of the ``name`` events within the recorded rows (from the first period's start to the last's
    end)."""
    t = _column(run, "time")
    try:
        times = np.asarray(run.events.times(name), dtype=float)
    except ValueError:  # an event the run's log does not name
        return np.zeros(0)
    if t.size == 0:
        return np.zeros(0)
    slack = 0.5 * _period(run)
    return times[np.isfinite(times) & (times >= t[0] - _period(run) - slack) & (times <= t[-1] + slack)]


def _period(run) -> float:
    return float(getattr(run.config, "period_s", 0.001))


def _heading(title: str, run) -> str:
    """A figure's title: what it shows, then the trial (geometry, gains, strides, disturbance pulses)."""
    config = run.config
    starts = np.asarray(run.stride_starts)
    n = int(starts.size)
    trial = (f"geometry {getattr(config, 'geometry', '?')}, gains {getattr(config, 'gains', '?')}, "
             f"{n} stride{'s' if n != 1 else ''} of {getattr(config, 'strides', '?')} asked")
    if not getattr(run, "completed", True):
        trial += " (the last ended without a heel strike)"
    pulses = len(_runs(_disturbed(run)))
    trial += f"; {pulses} disturbance pulse{'s' if pulses != 1 else ''}" if pulses else "; no disturbances"
    return "\n".join(textwrap.fill(line, 110) for line in (title, trial))


def new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def no_data(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.4")


# ---- the path (Fig. 9) ---------------------------------------------------------------------------------------

#: the point whose place marks each event on the path (the contact point for the plan's own event)
EVENT_POINT = {"heel_strike": "heel", "heel_lift": "heel", "toe_strike": "toe", "toe_off": "toe",
               "stance_end": "contact"}
#: how far past a stance an event still counts as the stance's, as a share of the stance (the toe leaves the belt a
#: little after the plan's end)
STANCE_SLACK = 0.1


def _event_points(run) -> dict[str, list[tuple[float, float]]]:
    """{event: [(x, z) of the point it concerns when it happened]}: heel events at the heel, toe events at the toe,
    the stance's end at the contact point, for the events within a stance (from its first period to a little after
    its last); the swing's events (a toe scuffing the raised belt) are the time series'."""
    t, dt = _column(run, "time"), _period(run)
    windows = [(t[a] - dt, t[b - 1] + max(dt, STANCE_SLACK * (t[b - 1] - t[a] + dt)))
               for a, b in _runs(_phases(run) != SWING)]
    points: dict[str, list[tuple[float, float]]] = {}
    for name in PATH_EVENTS:
        px, pz = _column(run, f"{EVENT_POINT[name]}_x"), _column(run, f"{EVENT_POINT[name]}_z")
        for when in _event_times(run, name):
            if any(lo - 0.5 * dt <= when <= hi for lo, hi in windows):
                points.setdefault(name, []).append((float(np.interp(when, t, px)), float(np.interp(when, t, pz))))
    return points


def draw_path(ax, run, segments) -> list:
    """Draw the stance segments, their plans, the surface, the pulses and the events; returns the legend's handles
    in the order they are to be read."""
    x, z = _column(run, "contact_x"), _column(run, "contact_z")
    tx, tz = _column(run, "target_x"), _column(run, "target_z")
    surface = _column(run, "surface_z")
    disturbed = _disturbed(run)
    paths = {}
    for phase, a, b in segments:
        name = PHASES[phase]
        colour = PATH_COLOURS.get(name, "tab:blue")
        point = "toe" if name == "toe_off" else "heel"
        ax.plot(x[a:b], surface[a:b], color="0.55", linewidth=0.6)
        ax.plot(tx[a:b], tz[a:b], color=colour, linestyle="--", linewidth=1.0, alpha=0.9)
        ax.plot(x[a:b], z[a:b], color=colour, linewidth=1.6)
        paths.setdefault(name, Line2D([], [], color=colour, linewidth=1.6,
                                      label=f"contact point ({point}), {name.replace('_', ' ')}"))
        hit = disturbed[a:b]
        if hit.any():
            ax.plot(np.where(hit, x[a:b], np.nan), np.where(hit, z[a:b], np.nan), color=DISTURBANCE_COLOUR,
                    linewidth=7.0, alpha=0.35, solid_capstyle="round", zorder=1)
    handles = [paths[p] for p in PHASES if p in paths]
    handles.append(Line2D([], [], color="0.3", linestyle="--", linewidth=1.0, label="plan (dashed, in its colour)"))
    handles.append(Line2D([], [], color="0.55", linewidth=0.6, label="treadmill surface under the contact point"))
    if any(disturbed[a:b].any() for _, a, b in segments):
        handles.append(Line2D([], [], color=DISTURBANCE_COLOUR, linewidth=7.0, alpha=0.35,
                              label="disturbance pulse"))
    for name, points in _event_points(run).items():
        colour, marker = EVENT_STYLE[name]
        px, pz = np.array(points).T
        where = "contact point" if EVENT_POINT[name] == "contact" else EVENT_POINT[name]
        handles.append(ax.plot(px, pz, linestyle="none", marker=marker, markersize=7, markerfacecolor=colour,
                               markeredgecolor="white", markeredgewidth=0.6, zorder=5,
                               label=f"{name.replace('_', ' ')} (at the {where})")[0])
    _motion_arrow(ax, run, segments)
    return handles


def _motion_arrow(ax, run, segments) -> None:
    """An arrow along the axes' top, the way the contact point moves over the stance (the belt carries it back)."""
    x = _column(run, "contact_x")
    _, a, b = segments[0]
    backward = x[b - 1] <= x[a]
    start, end = ((0.62, 0.93), (0.38, 0.93)) if backward else ((0.38, 0.93), (0.62, 0.93))
    ax.annotate("", xy=end, xytext=start, xycoords="axes fraction", textcoords="axes fraction",
                arrowprops={"arrowstyle": "-|>", "color": "0.2", "linewidth": 1.4, "mutation_scale": 14})
    ax.text(0.5, 0.95, "direction of motion", transform=ax.transAxes, ha="center", va="bottom", fontsize=8,
            color="0.2")


def _path_figure(run) -> Figure:
    segments = stance_segments(run)
    fig = new_figure((10.0, 8.5))
    axes = fig.subplots(2, 1, gridspec_kw={"height_ratios": (1.0, 1.3)})
    titles = ("(a) true scale (equal aspect)", "(b) the same, z scaled")
    if not segments:
        for ax, title in zip(axes, titles, strict=True):
            no_data(ax, "no stance with a plan in this run")
            ax.set_title(title, loc="left", fontsize=10)
    else:
        for k, (ax, title) in enumerate(zip(axes, titles, strict=True)):
            handles = draw_path(ax, run, segments)
            ax.set_xlabel("x, forward of the hip [m]")
            ax.set_ylabel("z, above the hip [m]")
            ax.grid(True, linewidth=0.4, alpha=0.5)
            if k == 0:
                ax.set_aspect("equal", adjustable="datalim")
            else:
                ax.margins(x=0.03, y=0.18)
            ax.set_title(title, loc="left", fontsize=10)
        (x0, x1), (z0, z1) = axes[1].get_xlim(), axes[1].get_ylim()
        box = axes[1].get_position()
        stretch = ((x1 - x0) / (z1 - z0)) * (box.height * fig.get_figheight()) / (box.width * fig.get_figwidth())
        axes[1].set_title(f"{titles[1]} ×{stretch:.1f} against x", loc="left", fontsize=10)
        axes[1].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.suptitle(_heading("MIT-Skywalker: the contact point's path against the plan over the stance (cf. Fig. 9)",
                          run), fontsize=TITLE_FONTSIZE)
    fig.tight_layout()
    return fig


# ---- the time series -----------------------------------------------------------------------------------------

def _shade_phases(ax, run) -> None:
    t, dt = _column(run, "time"), _period(run)
    for phase, a, b in _phase_runs(run):
        ax.axvspan(t[a] - dt, t[b - 1], color=PHASE_COLOURS.get(PHASES[phase], "white"), alpha=0.6, linewidth=0,
                   zorder=0)


def _mark_disturbances(ax, run) -> None:
    t, dt = _column(run, "time"), _period(run)
    for a, b in _runs(_disturbed(run)):
        ax.axvspan(t[a] - dt, t[b - 1], ymin=0.92, ymax=1.0, color=DISTURBANCE_COLOUR, alpha=0.6, linewidth=0)


def _mark_events(ax, run) -> None:
    for name in ALL_EVENTS:
        colour = EVENT_STYLE[name][0]
        for when in _event_times(run, name):
            ax.axvline(when, color=colour, linewidth=0.9, alpha=0.8, linestyle=(0, (4, 2)), zorder=1)


def _limit_lines(ax, limit: float, name: str) -> str:
    """Dashed lines at +-``limit``, taken into view when the data reaches half of it; otherwise they stay out of
    view (the data would be flattened) and the panel's title says so. Returns the title's note."""
    low, high = ax.get_ylim()
    reach = max(abs(low), abs(high))
    shown = reach >= 0.5 * limit
    for sign in (1.0, -1.0):
        ax.axhline(sign * limit, color="darkred", linestyle="-.", linewidth=1.0,
                   label=f"± {name} limit" if sign > 0 and shown else "_")
    if shown:
        span = 2.2 * limit if low < 0.0 < high else 1.1 * limit
        ax.set_ylim(min(low, -1.05 * limit) if low < 0.0 else low - 0.02 * span,
                    max(high, 1.05 * limit) if high > 0.0 else high + 0.02 * span)
        return ""
    ax.set_ylim(low, high)
    return f" (limit ±{limit:g}, out of view)"


def _time_series_figure(run) -> Figure:
    t = _column(run, "time")
    hardware = getattr(run.config, "hardware", None)
    fig = new_figure((11.0, 12.5))
    axes = fig.subplots(5, 1, sharex=True)
    error = np.hypot(_column(run, "contact_x") - _column(run, "target_x"),
                     _column(run, "contact_z") - _column(run, "target_z")) * 1e3

    ax = axes[0]
    ax.plot(t, error, color="black", linewidth=1.0, label="|contact - target|")
    if not np.isfinite(error).any():
        no_data(ax, "no plan in this run")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("error [mm]")
    ax.set_title("(a) contact point's distance from the plan (none in the swing)", loc="left", fontsize=10)

    ax = axes[1]
    ax.plot(t, _column(run, "heel_normal"), color="tab:red", linewidth=1.0, label="heel")
    ax.plot(t, _column(run, "toe_normal"), color="tab:green", linewidth=1.0, label="toe")
    ax.set_ylabel("normal force [N]")
    ax.set_title("(b) the treadmill's normal forces on heel and toe", loc="left", fontsize=10)

    ax = axes[2]
    ax.plot(t, _column(run, "cam_torque_asked"), color="0.55", linewidth=0.9, label="asked")
    ax.plot(t, _column(run, "cam_torque"), color="tab:blue", linewidth=1.1, label="given")
    note = _limit_lines(ax, float(hardware.cam_torque_limit_nm), "torque") if hardware is not None else ""
    ax.set_ylabel("cam torque [N m]")
    ax.set_title(f"(c) cam motor torque at the cam{note}", loc="left", fontsize=10)

    ax = axes[3]
    ax.plot(t, _column(run, "belt_command_asked"), color="0.55", linewidth=0.9, label="asked")
    ax.plot(t, _column(run, "belt_command"), color="tab:blue", linewidth=1.1, label="commanded")
    ax.plot(t, _column(run, "belt_speed"), color="tab:orange", linewidth=1.0, label="belt speed")
    note = _limit_lines(ax, float(hardware.belt_speed_limit_m_s), "speed") if hardware is not None else ""
    ax.set_ylabel("belt speed [m/s]")
    ax.set_title(f"(d) belt speed{note}", loc="left", fontsize=10)

    ax = axes[4]
    ax.plot(t, _column(run, "hip") * DEG_PER_RAD, color="tab:blue", linewidth=1.1, label="hip")
    ax.plot(t, _column(run, "knee") * DEG_PER_RAD, color="tab:orange", linewidth=1.1, label="knee")
    ax.set_ylabel("angle [deg]")
    ax.set_xlabel("time [s]")
    ax.set_title("(e) joint angles (hip flexion forward, knee flexion)", loc="left", fontsize=10)

    for ax in axes:
        ax.set_ylim(ax.get_ylim())  # the shading must not move the limits
        _shade_phases(ax, run)
        _mark_events(ax, run)
        _mark_disturbances(ax, run)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(loc="upper right", fontsize=8, frameon=True, framealpha=0.8)
    if t.size:
        axes[-1].set_xlim(t[0] - _period(run), t[-1])
    handles = [Patch(color=PHASE_COLOURS[p], label=f"phase: {p.replace('_', ' ')}") for p in PHASES]
    present = [n for n in ALL_EVENTS if _event_times(run, n).size]
    handles += [Line2D([], [], color=EVENT_STYLE[n][0], linestyle=(0, (4, 2)), label=n.replace("_", " "))
                for n in present]
    if _disturbed(run).any():
        handles.append(Patch(color=DISTURBANCE_COLOUR, alpha=0.6, label="disturbance pulse"))
    fig.suptitle(_heading("MIT-Skywalker trial over time", run), fontsize=TITLE_FONTSIZE)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.955))
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.962), ncol=min(6, len(handles)),
               fontsize=8, frameon=False)
    fig.subplots_adjust(top=0.90)
    return fig


# ---- the stick figure ----------------------------------------------------------------------------------------

def _leg_points(run, q1: float, q2: float) -> dict[str, np.ndarray]:
    packed = run.packed
    l1 = float(packed.leg[OFFSET_LEG.ix.thigh_length])
    return {"hip": np.zeros(2), "knee": np.array([l1 * np.sin(q1), -l1 * np.cos(q1)]),
            "ankle": np.array(tl.ankle_position(q1, q2, packed.leg)),
            "heel": np.array(point_position(q1, q2, packed.heel)),
            "toe": np.array(point_position(q1, q2, packed.toe))}


def _draw_leg(ax, p: dict[str, np.ndarray], colour: str) -> None:
    chain = np.array([p["hip"], p["knee"], p["ankle"]])
    ax.plot(chain[:, 0], chain[:, 1], color=colour, linewidth=2.5, solid_capstyle="round")
    foot = np.array([p["ankle"], p["heel"], p["toe"], p["ankle"]])
    ax.fill(foot[:, 0], foot[:, 1], color=colour, alpha=0.3, linewidth=0)
    ax.plot(foot[:, 0], foot[:, 1], color=colour, linewidth=1.5)
    joints = np.array([p["hip"], p["knee"], p["ankle"]])
    ax.plot(joints[:, 0], joints[:, 1], linestyle="none", marker="o", markersize=5, markerfacecolor="white",
            markeredgecolor=colour)


def _stick_figure(run) -> Figure:
    t = _column(run, "time")
    moments = sorted((float(_event_times(run, n)[0]), n) for n in ALL_EVENTS if _event_times(run, n).size)
    n = max(1, len(moments))
    cols = min(3, n)
    rows = -(-n // cols)
    fig = new_figure((max(9.0, 4.0 * cols + 0.6), 3.4 * rows + 1.0))
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)).ravel()
    if not moments or t.size == 0:
        no_data(axes[0], "no events in this run")
    for ax, (when, name) in zip(axes, moments, strict=False):
        colour = EVENT_STYLE[name][0]
        q1 = float(np.interp(when, t, _column(run, "hip")))
        q2 = float(np.interp(when, t, _column(run, "knee")))
        surface = float(np.interp(when, t, _column(run, "surface_z")))
        ax.axhspan(surface - 0.08, surface, color="0.85", linewidth=0)
        ax.axhline(surface, color="0.4", linewidth=1.0)
        _draw_leg(ax, _leg_points(run, q1, q2), colour)
        k = int(np.clip(np.searchsorted(t, when), 0, t.size - 1))
        ax.plot(_column(run, "contact_x")[k], _column(run, "contact_z")[k], marker="o", markersize=5,
                color="tab:blue", linestyle="none", label="contact point")
        tx, tz = _column(run, "target_x")[k], _column(run, "target_z")[k]
        if np.isfinite(tx) and np.isfinite(tz):
            ax.plot(tx, tz, marker="x", markersize=7, color="black", linestyle="none", label="target")
        ax.set_title(f"{name.replace('_', ' ')}, t = {when:.3f} s ({PHASES[int(_phases(run)[k])].replace('_', ' ')})",
                     fontsize=10, color=colour)
        ax.set_aspect("equal")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(loc="upper right", fontsize=7, frameon=False)
    for ax in axes[len(moments):] if moments else axes[1:]:
        ax.set_visible(False)
    for ax in axes:
        ax.set_xlim(-0.75, 0.75)
        ax.set_ylim(-1.15, 0.1)
    for ax in axes.reshape(rows, cols)[:, 0]:
        ax.set_ylabel("z, above the hip [m]")
    for ax in axes[max(0, len(moments) - cols):max(1, len(moments))]:  # the lowest shown in each column
        ax.set_xlabel("x, forward of the hip [m]")
        ax.xaxis.set_tick_params(labelbottom=True)
    fig.suptitle(_heading("MIT-Skywalker: the leg at the first of each event (hip at the origin; treadmill surface"
                          " grey)", run), fontsize=TITLE_FONTSIZE)
    fig.tight_layout()
    return fig
