"""The trial figures (after Jezernik 2004 Figs. 5-7) are written as non-empty PNG files."""

from __future__ import annotations

import struct

import pytest

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.figures import describe, trial_figures
from cogait.devices.lokomat.simulate import simulate
from cogait.patient.virtual_patient import VirtualPatient

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk."""
    assert data[:8] == PNG_MAGIC
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module", params=["impedance", "direct", "none"])
def short_result(request):
    desired = TrajectoryParams.from_degrees(a1=1.05, d1=-4, a2=0.95, d2=-4)
    config = LokomatConfig(algorithm=request.param, strides=35, patient=VirtualPatient(desired=desired))
    return simulate(config)


def test_trial_figures_write_non_empty_pngs(short_result, tmp_path):
    """trial_figures writes fig5, fig6 and fig7 as valid PNGs with a positive image size."""
    paths = trial_figures(short_result, tmp_path / "figs", prefix="t_")
    assert [p.name for p in paths] == ["t_fig5.png", "t_fig6.png", "t_fig7.png"]
    for path in paths:
        data = path.read_bytes()
        assert data[:8] == PNG_MAGIC
        width, height = png_size(data)
        assert width > 0 and height > 0
        assert len(data) > 1000


def test_result_plot_delegates_to_trial_figures(short_result, tmp_path):
    """LokomatResult.plot(out_dir) writes the same three figures and returns their paths."""
    paths = short_result.plot(tmp_path)
    assert sorted(p.name for p in paths) == ["fig5.png", "fig6.png", "fig7.png"]
    assert all(p.stat().st_size > 0 for p in paths)


def test_titles_name_algorithm_minimiser_and_estimator(short_result):
    """The figure titles say which algorithm, minimiser and estimator made the trial."""
    text = describe(short_result.metrics)
    metrics = short_result.metrics
    assert metrics["algorithm"] in text
    assert metrics["estimator"].replace("_", " ") in text
    if metrics["algorithm"] != "none":
        assert metrics["optimiser"].replace("_", "-") in text


def test_fig6_draws_the_trajectories_in_degrees(short_result):
    """Fig. 6's curves are eq. (5) for the initial, desired and adapted parameters, in degrees."""
    import numpy as np

    from cogait.devices.lokomat.figures import _fig6_trajectories
    from cogait.gait.nominal import NominalGait

    fig = _fig6_trajectories(short_result)
    gait = NominalGait(short_result.config.stride_period_s)
    wanted = {"initial": TrajectoryParams.from_array(short_result.params[0]),
              "desired": TrajectoryParams.from_degrees(**short_result.metrics["desired_params"]),
              "adapted": TrajectoryParams.from_degrees(**short_result.metrics["final_params"])}
    for j, ax in enumerate(fig.axes[:2]):
        lines = {line.get_label(): line for line in ax.get_lines()}
        assert set(wanted) <= set(lines)
        for label, params in wanted.items():
            t = lines[label].get_xdata()
            np.testing.assert_allclose(lines[label].get_ydata(), np.degrees(params.angles(gait, t)[:, j]),
                                       atol=1e-9)


def test_fig7_draws_every_parameter_per_stride(short_result):
    """Fig. 7 has one panel per parameter whose step curve is that parameter over strides (d in degrees)."""
    import numpy as np

    from cogait.devices.lokomat.figures import _fig7_parameters

    fig = _fig7_parameters(short_result)
    panels = fig.axes[:6]
    expected = np.array(short_result.params, dtype=float)
    expected[:, [2, 5]] = np.degrees(expected[:, [2, 5]])
    columns = [0, 3, 1, 4, 2, 5]  # panels run row-wise: (a1, a2), (c1, c2), (d1, d2)
    for ax, col in zip(panels, columns, strict=True):
        adapted = [line for line in ax.get_lines() if line.get_label() == "adapted"]
        curve = adapted[0] if adapted else ax.get_lines()[0]
        np.testing.assert_allclose(curve.get_ydata()[: expected.shape[0]], expected[:, col], atol=1e-9)


def test_figures_show_the_estimate_the_bounds_and_the_trial(short_result):
    """Fig. 5 plots the estimated torque beside the true one; Fig. 7 draws both of the therapist's bounds in each of
    its six panels (an adapting law); a label heads every title."""
    from cogait.devices.lokomat.figures import _fig5_torques_and_z, _fig7_parameters

    fig5 = _fig5_torques_and_z(short_result, "trial 3 of 10")
    labels = [line.get_label() for line in fig5.axes[0].get_lines()]
    assert "hip, estimated" in labels and "hip, true" in labels
    assert fig5.get_suptitle().splitlines()[1] == "trial 3 of 10"
    fig7 = _fig7_parameters(short_result)
    bound_lines = [line for ax in fig7.axes for line in ax.get_lines() if line.get_label() == "therapist's bounds"]
    assert len(bound_lines) == (0 if short_result.metrics["algorithm"] == "none" else 12)


#: a long label as the Table I reproduction writes one (cogait.sim.reproduce_figures)
LONG_LABEL = ("Table I, seed_protocol: trial 1 of 10 (the seed's Fig. 5 gait: a1=1.05, c1=1, d1=-4, a2=0.95, "
              "c2=1, d2=-4; seed 0)")


def _figure_drawers():
    from cogait.devices.lokomat.figures import _fig5_torques_and_z, _fig6_trajectories, _fig7_parameters

    return {"fig5": _fig5_torques_and_z, "fig6": _fig6_trajectories, "fig7": _fig7_parameters}


def _shown(ax, line) -> bool:
    """Whether some of ``line`` falls inside the axes' box, in display coordinates."""
    path = line.get_transform().transform_path(line.get_path())
    return path.intersects_bbox(ax.bbox, filled=False)


def test_fig6_title_carries_the_trial_label(short_result):
    """Fig. 6's title names the trial's label, not the name of its last curve."""
    from cogait.devices.lokomat.figures import _fig6_trajectories

    assert _fig6_trajectories(short_result, "trial 3 of 10").get_suptitle().splitlines()[1] == "trial 3 of 10"


@pytest.mark.parametrize("name", ["fig5", "fig6", "fig7"])
def test_long_titles_fit_inside_the_figure(short_result, name, monkeypatch):
    """With a long trial label every text the figure draws (its title first) lies inside the figure's edges."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    drawn = []  # (text, its box) as drawn: a tick outside the axes' limits keeps a Text that is never drawn
    draw = Text.draw

    def record(self, renderer):
        draw(self, renderer)
        if self.get_visible() and self.get_text().strip():
            drawn.append((self.get_text(), self.get_window_extent(renderer)))

    monkeypatch.setattr(Text, "draw", record)
    fig = _figure_drawers()[name](short_result, LONG_LABEL)
    FigureCanvasAgg(fig).draw()
    edge = fig.bbox
    assert fig.get_suptitle() in [text for text, _ in drawn]
    for text, box in drawn:
        assert edge.x0 - 0.5 <= box.x0 and box.x1 <= edge.x1 + 0.5, (text, box, edge.bounds)
        assert edge.y0 - 0.5 <= box.y0 and box.y1 <= edge.y1 + 0.5, (text, box, edge.bounds)
    assert " ".join(LONG_LABEL.split()) in " ".join(fig.get_suptitle().split())  # wrapped, not cut


def test_fig7_legend_names_only_lines_in_view(short_result):
    """Every entry of a Fig. 7 legend names a line that lies inside its panel's limits."""
    from cogait.devices.lokomat.figures import _fig7_parameters

    fig = _fig7_parameters(short_result)
    legends = 0
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        legends += 1
        for entry in legend.get_texts():
            lines = [line for line in ax.get_lines() if line.get_label() == entry.get_text()]
            assert any(_shown(ax, line) for line in lines), (ax.get_ylabel(), entry.get_text(), ax.get_ylim())
    assert legends == 2


def test_fig5_estimate_stays_visible_on_the_truth(short_result):
    """Fig. 5's estimate is drawn above the true torque and with markers the true line lacks, so that it shows
    where the two coincide (open loop the estimator is handed the truth)."""
    from cogait.devices.lokomat.figures import _fig5_torques_and_z

    lines = {line.get_label(): line for line in _fig5_torques_and_z(short_result).axes[0].get_lines()}
    for joint in ("hip", "knee"):
        true, estimate = lines[f"{joint}, true"], lines[f"{joint}, estimated"]
        assert estimate.get_zorder() > true.get_zorder()
        assert true.get_marker() in ("None", "", None, " ")
        assert estimate.get_marker() not in ("None", "", None, " ")
        assert estimate.get_markerfacecolor() != estimate.get_color()


def _table1_report(means: dict):
    """A Table I report of made-up trials: every column of every block near -40 %, except ``means``
    {(configuration, algorithm, column): mean fraction}."""
    import numpy as np

    from cogait.sim.reproduce import ALGORITHMS, COLUMNS, TRIALS_PER_ALGORITHM, Table1Report

    rng = np.random.default_rng(0)
    rows = {}
    for conf in ("cogait", "seed_method"):
        rows[conf] = {}
        for alg in ALGORITHMS:
            n = TRIALS_PER_ALGORITHM[alg]
            values = {c: means.get((conf, alg, c), -0.4) + 0.05 * rng.standard_normal(n) for c in COLUMNS}
            rows[conf][alg] = [{c: float(values[c][i]) for c in COLUMNS} for i in range(n)]
    return Table1Report(rows=rows, examples={})


def test_table1_shows_every_bar_whole():
    """Table I's bars are the blocks' means, each bar and its SD whisker inside the axis (+85 % is not cut)."""
    import numpy as np

    from cogait.sim.reproduce import ALGORITHMS
    from cogait.sim.reproduce_figures import table1_figure

    report = _table1_report({("seed_method", "inverse", "hip_torque_change"): 0.85,
                             ("cogait", "direct", "knee_error_change"): -1.3})
    fig = table1_figure(report)
    for ax, alg in zip(fig.axes, ALGORITHMS, strict=True):
        low, high = ax.get_ylim()
        heights = []
        for bars in (c for c in ax.containers if hasattr(c, "datavalues")):
            values = np.asarray(bars.datavalues)
            heights += list(values)
            whiskers = bars.errorbar.lines[2][0].get_segments()
            for y in [values, *(np.array([seg[:, 1] for seg in whiskers]).T)]:
                assert np.all((low < np.asarray(y)) & (np.asarray(y) < high)), (alg, y, (low, high))
        blocks = {conf: report.block(conf)[alg] for conf in ("cogait", "seed_method")}
        for block in blocks.values():
            for summary in block.values():
                assert np.min(np.abs(np.asarray(heights) - 100 * summary["mean"])) < 1e-9
