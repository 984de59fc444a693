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
    """Fig. 5 plots the estimated torque beside the true one; Fig. 7 draws the therapist's bounds (an adapting law);
    a label heads every title."""
    from cogait.devices.lokomat.figures import _fig5_torques_and_z, _fig7_parameters

    fig5 = _fig5_torques_and_z(short_result, "trial 3 of 10")
    labels = [line.get_label() for line in fig5.axes[0].get_lines()]
    assert "hip, estimated" in labels and "hip, true" in labels
    assert fig5.get_suptitle().splitlines()[1] == "trial 3 of 10"
    fig7 = _fig7_parameters(short_result)
    bound_lines = [line for ax in fig7.axes for line in ax.get_lines() if line.get_label() == "therapist's bounds"]
    assert len(bound_lines) == (0 if short_result.metrics["algorithm"] == "none" else 6)
