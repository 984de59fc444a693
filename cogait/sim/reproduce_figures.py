"""Figures of the Table I reproduction: the seed-style trial figures of the Fig. 5 example for each
algorithm and configuration, and Table I as grouped bars beside the seed's numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cogait.devices.lokomat.figures import trial_figures

#: The least the Table I axis shows [%]: down past -100 % (an error or torque gone) and up past the seed's worst
#: change, so that runs compare at a glance; it grows to take in every bar and its SD whisker.
Y_LIMITS = (-110.0, 60.0)
Y_MARGIN = 5.0  # [%] between the longest bar or whisker and the axis' edge
LABELS = {"hip_error_change": "hip error", "knee_error_change": "knee error",
          "hip_torque_change": "hip torque", "knee_torque_change": "knee torque"}


def table1_figures(report, out_dir: Path) -> list[Path]:
    """Write all figures under ``out_dir``; returns their paths."""
    from cogait.sim.reproduce import TRIALS_PER_ALGORITHM

    out_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for conf, results in report.examples.items():
        for alg, result in results.items():
            desired = ", ".join(f"{k}={v:g}" for k, v in result.metrics["desired_params"].items())
            label = (f"Table I, {conf}: trial 1 of {TRIALS_PER_ALGORITHM[alg]} (the seed's Fig. 5 gait: "
                     f"{desired}; seed {result.config.seed})")
            paths += trial_figures(result, out_dir, prefix=f"{conf}_{alg}_", label=label)
    path = out_dir / "table1.png"
    table1_figure(report).savefig(path, dpi=120)
    return [*paths, path]


def table1_figure(report) -> Figure:
    """Table I as grouped bars (mean ± SD, %): per algorithm, each configuration run here and the seed's."""
    from cogait.sim.reproduce import ALGORITHMS, COLUMNS, SEED_TABLE1

    blocks = {"cogait (LM, compensated baseline)": report.block("cogait")}
    if report.rows.get("cogait_brace"):
        blocks["cogait, patient at the braces"] = report.block("cogait_brace")
    blocks["seed method, closed loop"] = report.block("seed_method")
    if report.rows.get("seed_protocol"):
        blocks["seed method, open loop (seed's protocol)"] = report.block("seed_protocol")
    # {algorithm: [(name, means, sds, colour)]} in %, the seed's printed numbers last; a colour per
    # configuration, the same in every panel whichever algorithms it ran
    bars = {alg: [(name, [100 * block[alg][c]["mean"] for c in COLUMNS], [100 * block[alg][c]["sd"] for c in COLUMNS],
                   f"C{i}") for i, (name, block) in enumerate(blocks.items()) if alg in block] for alg in ALGORITHMS}
    for alg in ALGORITHMS:
        bars[alg].append(("Jezernik 2004, Table I", [100 * SEED_TABLE1[alg][c][0] for c in COLUMNS],
                          [100 * SEED_TABLE1[alg][c][1] for c in COLUMNS], "0.6"))
    ends = [m + sign * s for rows in bars.values() for _, means, sds, _ in rows
            for m, s in zip(means, sds, strict=True) for sign in (-1.0, 1.0)]
    y_limits = (min(Y_LIMITS[0], min(ends) - Y_MARGIN), max(Y_LIMITS[1], max(ends) + Y_MARGIN))

    fig = Figure(figsize=(13, 4))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(ALGORITHMS), sharey=True)
    x = np.arange(len(COLUMNS))
    width = 0.8 / (len(blocks) + 1)
    for ax, alg in zip(axes, ALGORITHMS, strict=True):
        # slots by configuration, so that an algorithm one configuration lacks leaves its gap
        slots = {name: i for i, name in enumerate([*blocks, "Jezernik 2004, Table I"])}
        for name, means, sds, colour in bars[alg]:
            ax.bar(x + (slots[name] - len(blocks) / 2) * width, means, width, yerr=sds, capsize=3, label=name,
                   color=colour)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylim(*y_limits)
        ax.set_xticks(x, [LABELS[c] for c in COLUMNS], rotation=20)
        ax.set_title(f"{alg} dynamics" if alg != "impedance" else "impedance control")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("relative change [%] (mean ± SD)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9)
    fig.suptitle("Table I: relative change of trajectory error and interaction torque (negative is better)")
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return fig
