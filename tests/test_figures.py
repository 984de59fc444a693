"""The trial figures (after Jezernik 2004 Figs. 5-7) are written as non-empty PNG files."""

from __future__ import annotations

import struct

import pytest

from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.figures import describe, trial_figures
from cogait.devices.lokomat.simulate import simulate
from cogait.gait.parameterisation import TrajectoryParams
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
