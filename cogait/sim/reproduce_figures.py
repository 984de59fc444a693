"""Figures of the Table I reproduction: the seed-style trial figures of the Fig. 5 example for each
algorithm and configuration, and Table I as grouped bars beside the seed's numbers."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cogait.devices.lokomat.figures import trial_figures  # noqa: E402

Y_LIMITS = (-110.0, 60.0)
LABELS = {"hip_error_change": "hip error", "knee_error_change": "knee error",
          "hip_torque_change": "hip torque", "knee_torque_change": "knee torque"}


def table1_figures(report, out_dir: Path) -> list[Path]:
    """Write all figures under ``out_dir``; returns their paths."""
    from cogait.sim.reproduce import ALGORITHMS, COLUMNS, SEED_TABLE1

    out_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    from cogait.sim.reproduce import TRIALS_PER_ALGORITHM

    for conf, results in report.examples.items():
        for alg, result in results.items():
            desired = ", ".join(f"{k}={v:g}" for k, v in result.metrics["desired_params"].items())
            label = (f"Table I, {conf}: trial 1 of {TRIALS_PER_ALGORITHM[alg]} (the seed's Fig. 5 gait: "
                     f"{desired}; seed {result.config.seed})")
            paths += trial_figures(result, out_dir, prefix=f"{conf}_{alg}_", label=label)
    blocks = {"cogait (LM, compensated baseline)": report.block("cogait")}
    if report.rows.get("cogait_brace"):
        blocks["cogait, patient at the braces"] = report.block("cogait_brace")
    blocks["seed method, closed loop"] = report.block("seed_method")
    if report.rows.get("seed_protocol"):
        blocks["seed method, open loop (seed's protocol)"] = report.block("seed_protocol")
    fig, axes = plt.subplots(1, len(ALGORITHMS), figsize=(13, 4), sharey=True)
    x = np.arange(len(COLUMNS))
    width = 0.8 / (len(blocks) + 1)
    for ax, alg in zip(axes, ALGORITHMS, strict=True):
        for i, (name, block) in enumerate(blocks.items()):
            if alg not in block:
                continue
            means = [100 * block[alg][c]["mean"] for c in COLUMNS]
            sds = [100 * block[alg][c]["sd"] if mean <= Y_LIMITS[1] else 0.0  # no bar for off-scale means
                   for c, mean in zip(COLUMNS, means, strict=True)]
            ax.bar(x + (i - len(blocks) / 2) * width, np.clip(means, *Y_LIMITS), width, yerr=sds, capsize=3,
                   label=name)
            for xi, mean in zip(x + (i - len(blocks) / 2) * width, means, strict=True):
                if mean > Y_LIMITS[1]:  # off the scale: say by how much
                    ax.text(xi, Y_LIMITS[1] * 0.95, f"{mean:+.0f}%", ha="center", va="top", rotation=90,
                            fontsize=8, color="white")
        seed_means = [100 * SEED_TABLE1[alg][c][0] for c in COLUMNS]
        seed_sds = [100 * SEED_TABLE1[alg][c][1] for c in COLUMNS]
        ax.bar(x + len(blocks) / 2 * width, seed_means, width, yerr=seed_sds, capsize=3,
               label="Jezernik 2004, Table I", color="0.6")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylim(Y_LIMITS[0], Y_LIMITS[1])
        ax.set_xticks(x, [LABELS[c] for c in COLUMNS], rotation=20)
        ax.set_title(f"{alg} dynamics" if alg != "impedance" else "impedance control")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("relative change [%] (mean ± SD)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9)
    fig.suptitle("Table I: relative change of trajectory error and interaction torque (negative is better)")
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    path = out_dir / "table1.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [*paths, path]
