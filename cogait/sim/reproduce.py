"""Reproduction of Jezernik 2004, Table I: the three algorithms adapting to 10/10/7 desired gaits.

Protocol (section II-G/I): each trial walks 100 strides of 2 s; the patient follows the reference for
30 strides, then pushes toward its desired trajectory; adaptation runs every stride. The seed does not
list its desired trajectories; cogait's ten are below, the Fig. 5 example first, spanning amplitude
+-10 %, period +-5 % and offsets +-5 deg. The impedance algorithm uses the first seven, as the seed
tested seven.

Four configurations run on the same patients:
- ``cogait``: closed loop, cogait's defaults (compensated passive baseline, Levenberg-Marquardt, the
  models of :func:`cogait.devices.lokomat.config.default_adaptation`), the patient pushing at its joints;
- ``cogait_brace``: the same with the patient pushing at the braces (the seed's virtual patient);
- ``seed_method``: closed loop, the seed's choices (double moving average, steepest descent, eqs. 7
  and 12 as printed, :func:`cogait.devices.lokomat.config.seed_adaptation`), the patient at the braces;
- ``seed_protocol``: the seed's own protocol for the inverse and direct laws, open loop on the true
  interaction torques (:mod:`cogait.devices.lokomat.open_loop`), with the seed's method and patient. (The
  seed ran only its impedance law closed loop; that row is ``seed_method``'s.)
Every trial runs its 100 strides to the end: no configuration picks a stopping stride.
Columns are fractions (-0.41 is the seed's -41 %): relative error change at hip and knee and relative
interaction-torque change at hip and knee, as defined in :mod:`cogait.devices.lokomat.metrics`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import stats

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig, seed_adaptation
from cogait.devices.lokomat.open_loop import simulate_open_loop
from cogait.devices.lokomat.result import LokomatResult
from cogait.devices.lokomat.simulate import simulate
from cogait.errors import ConfigError
from cogait.patient.virtual_patient import VirtualPatient

ALGORITHMS = ("inverse", "direct", "impedance")
COLUMNS = ("hip_error_change", "knee_error_change", "hip_torque_change", "knee_torque_change")
TRIALS_PER_ALGORITHM = {"inverse": 10, "direct": 10, "impedance": 7}

#: Jezernik 2004, Table I (mean, SD) as fractions.
SEED_TABLE1 = {
    "inverse": {"hip_error_change": (-0.411, 0.249), "knee_error_change": (-0.115, 0.150),
                "hip_torque_change": (-0.559, 0.147), "knee_torque_change": (-0.476, 0.176)},
    "direct": {"hip_error_change": (-0.612, 0.148), "knee_error_change": (-0.252, 0.200),
               "hip_torque_change": (-0.556, 0.055), "knee_torque_change": (-0.528, 0.050)},
    "impedance": {"hip_error_change": (-0.425, 0.160), "knee_error_change": (-0.204, 0.165),
                  "hip_torque_change": (-0.487, 0.052), "knee_torque_change": (-0.485, 0.088)},
}
SEED_WILCOXON_P_MIN = 0.14  # "p > 0.14" between the inverse and direct laws

#: Desired trajectories (d in degrees); the first is the seed's Fig. 5 example.
DESIRED_TRAJECTORIES = (
    {"a1": 1.05, "c1": 1.0, "d1": -4.0, "a2": 0.95, "c2": 1.0, "d2": -4.0},
    {"a1": 0.95, "c1": 1.0, "d1": 3.0, "a2": 1.05, "c2": 1.0, "d2": 2.0},
    {"a1": 1.10, "c1": 1.0, "d1": 0.0, "a2": 1.00, "c2": 1.0, "d2": -3.0},
    {"a1": 0.90, "c1": 1.0, "d1": -2.0, "a2": 1.10, "c2": 1.0, "d2": 3.0},
    {"a1": 1.00, "c1": 0.95, "d1": 2.0, "a2": 0.95, "c2": 0.95, "d2": 0.0},
    {"a1": 1.05, "c1": 1.05, "d1": -3.0, "a2": 1.05, "c2": 1.05, "d2": -2.0},
    {"a1": 0.92, "c1": 1.0, "d1": 4.0, "a2": 0.92, "c2": 1.0, "d2": 4.0},
    {"a1": 1.08, "c1": 0.97, "d1": -5.0, "a2": 1.08, "c2": 0.97, "d2": 1.0},
    {"a1": 0.97, "c1": 1.03, "d1": 5.0, "a2": 0.90, "c2": 1.03, "d2": -5.0},
    {"a1": 1.03, "c1": 1.0, "d1": -1.0, "a2": 1.12, "c2": 1.0, "d2": 5.0},
)
CONFIGURATIONS = ("cogait", "cogait_brace", "seed_method", "seed_protocol")
#: the patient's coupling in each configuration: the seed's rows use the seed's (section II-G)
COUPLING = {"cogait": "joint", "cogait_brace": "brace", "seed_method": "brace", "seed_protocol": "brace"}
OPEN_LOOP_ALGORITHMS = ("inverse", "direct")


def trial_config(algorithm: str, desired: dict, configuration: str, seed: int) -> LokomatConfig:
    """The LokomatConfig of one Table I trial."""
    patient = VirtualPatient(desired=TrajectoryParams.from_degrees(**desired), coupling=COUPLING[configuration])
    if configuration in ("seed_method", "seed_protocol"):
        return LokomatConfig(algorithm=algorithm, estimator="double_moving_average", patient=patient,
                             adaptation=seed_adaptation(algorithm), seed=seed)
    return LokomatConfig(algorithm=algorithm, patient=patient, seed=seed)


def summarise(rows: list[dict]) -> dict:
    """{column: {"mean", "sd", "values"}} over trials (sample SD; values per trial, in trial order)."""
    out = {}
    for col in COLUMNS:
        x = np.array([r[col] for r in rows], dtype=float)
        out[col] = {"mean": float(np.mean(x)), "sd": float(np.std(x, ddof=1)) if x.size > 1 else 0.0,
                    "values": x.tolist()}
    return out


def wilcoxon_by_column(inverse: list[dict], direct: list[dict]) -> dict:
    """Wilcoxon signed-rank p-value per column between paired inverse and direct trials."""
    out = {}
    for col in COLUMNS:
        x = np.array([r[col] for r in inverse])
        y = np.array([r[col] for r in direct])
        out[col] = float(stats.wilcoxon(x, y).pvalue) if np.any(x != y) else 1.0
    return out


def holm_adjusted(p_values: dict) -> dict:
    """Holm's step-down adjustment of a family of p-values (same keys): the k-th smallest is multiplied by
    (m - k + 1), kept monotone and capped at 1, so that any adjusted p < alpha holds family-wise."""
    order = sorted(p_values, key=p_values.get)
    m = len(order)
    out, running = {}, 0.0
    for k, key in enumerate(order):
        running = max(running, min(1.0, (m - k) * p_values[key]))
        out[key] = running
    return out


@dataclass
class Table1Report:
    """Per configuration and algorithm, the metrics of every trial; the Fig. 5 example's results."""

    rows: dict = field(default_factory=dict)  # rows[configuration][algorithm] -> list of metric dicts
    examples: dict = field(default_factory=dict)  # examples[configuration][algorithm] -> LokomatResult
    seed: int = 0

    def block(self, configuration: str) -> dict:
        """{algorithm: summary, "wilcoxon_p": min over columns (as the seed reports it),
        "wilcoxon_p_holm": the same corrected for the four tests, and both by column}."""
        rows = self.rows[configuration]
        out = {alg: summarise(rows[alg]) for alg in ALGORITHMS if rows.get(alg)}
        by_col = wilcoxon_by_column(rows["inverse"], rows["direct"])
        holm = holm_adjusted(by_col)
        out["wilcoxon_p"] = min(by_col.values())
        out["wilcoxon_p_by_column"] = by_col
        out["wilcoxon_p_holm"] = min(holm.values())
        out["wilcoxon_p_holm_by_column"] = holm
        return out

    def to_dict(self) -> dict:
        """The JSON contract: cogait's results per algorithm at the top, plus the seed-method run,
        the seed's printed numbers and the protocol."""
        top = self.block("cogait")
        if self.rows.get("cogait_brace"):
            top["cogait_brace"] = self.block("cogait_brace")
        top["seed_method"] = self.block("seed_method")
        if self.rows.get("seed_protocol"):
            top["seed_protocol"] = self.block("seed_protocol")
        top["seed_table1"] = {alg: {c: {"mean": m, "sd": s} for c, (m, s) in cols.items()}
                              for alg, cols in SEED_TABLE1.items()}
        example = trial_config("inverse", DESIRED_TRAJECTORIES[0], "cogait", self.seed)
        top["protocol"] = {"strides": example.strides, "stride_period_s": example.stride_period_s,
                           "onset_stride": example.patient.onset_stride, "coupling": dict(COUPLING),
                           "trials": dict(TRIALS_PER_ALGORITHM), "desired_trajectories_deg": DESIRED_TRAJECTORIES,
                           "seed": self.seed,
                           "wilcoxon_p": "smallest p over the four columns (inverse vs direct, paired), "
                                         "uncorrected as the seed's p > 0.14; wilcoxon_p_holm corrects it "
                                         "for the four tests (Holm)"}
        return top

    def format_table(self) -> str:
        """Table I: cogait, the seed's method run here, and the seed's printed numbers (mean +- SD, %)."""
        head = ["algorithm", "source", "hip error", "knee error", "hip torque", "knee torque"]
        lines = [" | ".join(f"{h:>14s}" for h in head)]
        lines.append("-" * len(lines[0]))
        blocks = {"cogait": self.block("cogait")}
        if self.rows.get("cogait_brace"):
            blocks["cogait, braces"] = self.block("cogait_brace")
        blocks["seed method"] = self.block("seed_method")
        if self.rows.get("seed_protocol"):
            blocks["seed open loop"] = self.block("seed_protocol")
        for alg in ALGORITHMS:
            for source, block in blocks.items():
                if alg not in block:
                    continue
                cells = [f"{100 * block[alg][c]['mean']:+6.1f}±{100 * block[alg][c]['sd']:4.1f}%"
                         for c in COLUMNS]
                lines.append(" | ".join(f"{x:>14s}" for x in [alg, source, *cells]))
            cells = [f"{100 * m:+6.1f}±{100 * s:4.1f}%" for m, s in SEED_TABLE1[alg].values()]
            lines.append(" | ".join(f"{x:>14s}" for x in [alg, "seed (paper)", *cells]))
        lines.append("")
        lines.append("Wilcoxon signed-rank, inverse vs direct (smallest p of the 4 columns; Holm-corrected "
                     "for the 4 tests): "
                     + ", ".join(f"{name} p = {block['wilcoxon_p']:.3f} ({block['wilcoxon_p_holm']:.3f})"
                                 for name, block in blocks.items())
                     + f"; paper p > {SEED_WILCOXON_P_MIN}")
        return "\n".join(lines)

    def plot(self, out_dir) -> list[Path]:
        """Figures like the seed's Fig. 5 (direct law), Fig. 6 (impedance law) and Fig. 7, plus Table I."""
        from cogait.sim.reproduce_figures import table1_figures

        return table1_figures(self, Path(out_dir))


def reproduce_config(seed: int = 0) -> dict:
    """The reproduction's resolved configuration: per configuration and algorithm the first trial's scenario
    (the others differ only in patient.desired, listed in the JSON's protocol, and in seed, the first's plus
    the trial's index)."""
    return {"paper": "jezernik2004", "seed": seed,
            "trials": {conf: {alg: trial_config(alg, DESIRED_TRAJECTORIES[0], conf, seed).to_mapping()
                              for alg in (OPEN_LOOP_ALGORITHMS if conf == "seed_protocol" else ALGORITHMS)}
                       for conf in CONFIGURATIONS}}


def reproduce_jezernik2004(seed: int = 0, progress: bool = False,
                           configurations: tuple[str, ...] = CONFIGURATIONS) -> Table1Report:
    """Run every Table I trial in the given configurations (101 trials of 200 s for all four)."""
    from tqdm import tqdm

    for conf in configurations:
        if conf not in CONFIGURATIONS:
            raise ConfigError("configurations", conf, "one of " + ", ".join(CONFIGURATIONS))
    jobs = [(conf, alg, i) for conf in configurations
            for alg in (OPEN_LOOP_ALGORITHMS if conf == "seed_protocol" else ALGORITHMS)
            for i in range(TRIALS_PER_ALGORITHM[alg])]
    report = Table1Report(rows={c: {a: [] for a in ALGORITHMS} for c in configurations},
                          examples={c: {} for c in configurations}, seed=seed)
    for conf, alg, i in tqdm(jobs, desc="Table I trials", unit="trial", disable=not progress):
        config = trial_config(alg, DESIRED_TRAJECTORIES[i], conf, seed + i)
        result: LokomatResult = (simulate_open_loop(config) if conf == "seed_protocol"
                                 else simulate(config, record=False))
        report.rows[conf][alg].append(result.metrics)
        if i == 0:
            report.examples[conf][alg] = result
    return report
