"""``benchmarks/ramp_response.py``: the line fit at the absolute mesh phase, the steady lines' interpolation
and the change a steady canceller leaves; its usage errors exit 2 before anything runs.

The script's runs are benchmark runs (a minute); here its arithmetic is checked on synthetic lines.
"""

from __future__ import annotations

import numpy as np
import pytest
from scripts import assert_usage_error, load_script  # noqa: E402


@pytest.fixture(scope="module")
def rr():
    return load_script("ramp_response")


def _lines(phasors: np.ndarray, periods: np.ndarray, mean: float = 0.3) -> np.ndarray:
    """Two channels of mesh-order lines ``Re(phasor exp(2 pi i h phi))`` plus a mean."""
    x = np.full((periods.size, phasors.shape[1]), mean)
    for i, h in enumerate((1, 2, 3)):
        x += np.real(phasors[i][None, :] * np.exp(2j * np.pi * h * periods)[:, None])
    return x


def test_line_phasors_recover_amplitude_and_absolute_phase(rr):
    truth = np.array([[1.0 + 2.0j, -0.5j], [0.3, 0.2 - 0.1j], [0.0, 0.05 + 0.05j]])
    periods = 7.25 + np.arange(400) / 13.3  # a fractional start: the phase is the absolute one, not from 0
    got = rr.line_phasors(_lines(truth, periods), periods)
    np.testing.assert_allclose(got, truth, atol=1e-9)
    rms = np.sqrt(np.sum(np.mean(np.abs(truth) ** 2, axis=1) / 2.0))
    assert rr.lines_rms(got) == pytest.approx(rms, rel=1e-9)


def test_steady_canceller_change(rr):
    """Cancelling lines equal to the ramp's leaves nothing; lines half as large in phase leave -6 dB; the same
    lines in anti-phase double them (+6 dB)."""
    r = np.array([[1.0 + 1.0j, 0.5], [0.2j, 0.1], [0.0, 0.0]])
    assert rr.lines_rms(r - r) == 0.0
    assert 20 * np.log10(rr.lines_rms(r - 0.5 * r) / rr.lines_rms(r)) == pytest.approx(-6.0206, abs=1e-3)
    assert 20 * np.log10(rr.lines_rms(r + r) / rr.lines_rms(r)) == pytest.approx(6.0206, abs=1e-3)


def test_interpolation_between_grid_speeds(rr):
    speeds = np.array([1.0, 1.1, 1.2])
    ph = np.stack([np.full((3, 2), 1.0 + 0j), np.full((3, 2), 1j), np.full((3, 2), -1.0 + 0j)])
    np.testing.assert_allclose(rr._interp(speeds, ph, 1.05), np.full((3, 2), 0.5 + 0.5j))
    np.testing.assert_allclose(rr._interp(speeds, ph, 1.1), np.full((3, 2), 1j))
    np.testing.assert_allclose(rr._interp(speeds, ph, 0.9), ph[0])  # outside the grid: its end
    np.testing.assert_allclose(rr._interp(speeds, ph, 1.3), ph[2])


@pytest.mark.parametrize("args", [["--seeds", "0"], ["--step", "0.5"], ["--jobs", "0"]])
def test_usage_errors_exit_2(args, tmp_path):
    assert_usage_error("ramp_response", args, tmp_path)


def test_rows_and_summary_carry_the_ramp_without_inertia_torque(rr):
    """Each group's row holds the ramp's, the steady and the no-inertia lines; the summary's columns are their
    differences (a ramp at half the steady amplitude: -6 dB; the no-inertia ramp equal to the steady: +0)."""
    steady_ph = np.full((3, 2), 1.0 + 0j)
    speeds = np.array([1.0, 2.0])
    steady = {0: (speeds, np.stack([steady_ph, steady_ph]))}
    ramps = {("run-down", 0): [(1.2, 0.5 * steady_ph), (1.8, 0.5 * steady_ph)]}
    no_inertia = {("run-down", 0): [(1.2, steady_ph), (1.8, steady_ph)]}
    rows = rr._rows(ramps, steady, no_inertia)
    assert [r["group"] for r in rows] == [0, 1]
    for r in rows:
        assert r["ramp_db"] - r["steady_db"] == pytest.approx(-6.0206, abs=2e-3)
        assert r["no_inertia_db"] == pytest.approx(r["steady_db"], abs=1e-9)
        assert r["steady_canceller_db"] == pytest.approx(0.0, abs=1e-9)  # |R - S| = |R|: nothing left
    table = rr._summary(rows, "cmd")
    line = next(x for x in table.splitlines() if x.startswith("| run-down | 1-1.6 |"))
    assert line.split("|")[6:9] == [" -6.0 ", " +0.0 ", " +0.0 "]
