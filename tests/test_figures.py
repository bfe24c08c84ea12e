"""The report's figures read as they should: lines per controller, stopped filters marked, one y range."""

from __future__ import annotations

import numpy as np
import pytest

from gear_bench.core.episodes import EpisodeSpec
from gear_bench.standard import figures


class _Kept:
    """``matplotlib.pyplot`` that keeps the figure it is asked to close (to look at it)."""

    def __init__(self):
        self.plt = figures.pyplot()
        self.fig = None

    def __getattr__(self, name):
        return getattr(self.plt, name)

    def close(self, fig):
        self.fig = fig


def test_group_rms_is_one_line_per_controller_with_every_value_in_range(tmp_path):
    kept = _Kept()
    series = [("uncontrolled", np.full(40, 2.0))] + [
        (f"c{i}", np.geomspace(1.0, 10.0 ** -(i + 1), 40)) for i in range(8)
    ]
    figures.fig_groups(kept, tmp_path / "g.png", "t", series)
    ax = kept.fig.axes[0]
    assert len(ax.lines) == 9 and not ax.patches  # lines, no bars
    lo, hi = ax.get_ylim()
    assert lo < 1e-8 and hi > 2.0  # the best controller is not cut off
    legend = ax.get_legend().get_window_extent(kept.fig.canvas.get_renderer())
    assert legend.x0 >= ax.get_window_extent().x1  # beside the axes, over no line
    assert (tmp_path / "g.png").stat().st_size > 0
    kept.plt.close(kept.fig)


def test_compare_marks_a_stopped_filter(tmp_path):
    kept = _Kept()
    spec = EpisodeSpec(n_mesh_periods=10)
    n = spec.n_samples
    series = [("uncontrolled", np.sin(np.arange(n))), ("FxLMS", np.sin(np.arange(n)), 3.0), ("VSMFxLMS", np.zeros(n))]
    figures._fig_compare(kept, tmp_path / "c.png", "t", [("step size 1e-3", series)], spec)
    ax_t = kept.fig.axes[0]
    labels = [line.get_label() for line in ax_t.lines]
    assert any("FxLMS: filter stopped at 3 mesh periods" in lab for lab in labels)
    assert not any("VSMFxLMS: filter stopped" in lab for lab in labels)
    assert any(line.get_xdata()[0] == 3.0 and line.get_linestyle() == ":" for line in ax_t.lines)  # the stop
    kept.plt.close(kept.fig)


def test_fft_panels_share_one_y_range(tmp_path):
    kept = _Kept()
    spec = EpisodeSpec(n_mesh_periods=10)
    n = spec.n_samples
    t = np.arange(n)
    series = [("a", np.sin(2 * np.pi * t / 20)), ("b", 1e-4 * np.sin(2 * np.pi * t / 10))]
    figures._fig_fft(kept, tmp_path / "f.png", "t", series, np.sin(2 * np.pi * t / 20) * 2, spec)
    limits = {ax.get_ylim() for ax in kept.fig.axes}
    assert len(limits) == 1
    kept.plt.close(kept.fig)


def test_realistic_rig_spectrum_and_time_axis_are_in_mesh_orders_and_periods_of_its_fixed_rate(tmp_path):
    """The realistic rig samples at a fixed 100 kHz: at Omega 0.52 a mesh period is sample_rate / f_mesh
    = 32.03 samples, not the env's tachometer count samples_per_mesh = 20. Its uncontrolled housing
    acceleration is dominated by the mesh line: its spectrum (final_spectrum, the FFT figure and the
    comparison figure) peaks at mesh order 1 (at 20 samples per mesh period: at order 0.62), and the
    comparison figure's time axis ends after the episode's 400 mesh periods (not 641)."""
    from gear_bench.core.episodes import STANDARD, rig_spec
    from gear_bench.core.plan import reference_task
    from gear_bench.core.runner import run_task

    spec = rig_spec(STANDARD.spec, "realistic").with_(frequency=0.52)
    assert abs(spec.samples_per_mesh_period - spec.env.samples_per_mesh) > 10  # the two counts differ here
    result, arrays = run_task(reference_task(spec, 0, "none", ()).config())
    assert result["status"] == "ok", result["message"]
    e = arrays["e"]
    bin_width = spec.samples_per_mesh_period / spec.final_window_samples  # mesh orders per FFT bin
    orders, amplitude = figures.final_spectrum(e, spec)
    assert abs(orders[1 + np.argmax(amplitude[1:])] - 1.0) < bin_width
    kept = _Kept()
    figures._fig_fft(kept, tmp_path / "f.png", "t", [("none", e)], e, spec)
    line = kept.fig.axes[0].lines[-1]
    assert abs(line.get_xdata()[np.argmax(line.get_ydata())] - 1.0) < bin_width
    kept.plt.close(kept.fig)
    figures._fig_compare(kept, tmp_path / "c.png", "t", [("step size 1e-3", [("uncontrolled", e)])], spec)
    ax_t, ax_f = kept.fig.axes[:2]
    assert ax_t.lines[0].get_xdata()[-1] == pytest.approx(spec.n_mesh_periods, abs=0.05)
    line = ax_f.lines[0]
    assert abs(line.get_xdata()[np.argmax(line.get_ydata())] - 1.0) < bin_width
    kept.plt.close(kept.fig)
