"""``rgb_array`` frames: gear-pair schematic and live sensor traces (matplotlib, Agg)."""

from __future__ import annotations

import math

import numpy as np


class Renderer:
    """One off-screen matplotlib figure, updated in place for every frame."""

    def __init__(self, env) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(6.4, 3.6), dpi=100)
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax_gear = self.fig.add_axes((0.02, 0.08, 0.36, 0.84))
        self.ax_sig = self.fig.add_axes((0.47, 0.15, 0.5, 0.75))
        g = env.params.geometry
        self.r1, self.r2 = g.pitch_radius_pinion * 1e3, g.pitch_radius_gear * 1e3
        self.z1, self.z2 = g.teeth_pinion, g.teeth_gear
        self.a = self.r1 + self.r2
        self.lines = [self.ax_sig.plot([], [], lw=1.0, label=name)[0] for name in env.sensors]
        self.ax_sig.set_xlabel("samples (last 400)")
        self.ax_sig.set_ylabel("sensor / b_c")
        self.ax_sig.legend(loc="upper right", fontsize=7)
        self.ax_sig.set_xlim(0, 400)

    def close(self) -> None:
        self.fig.clear()


def _gear_outline(cx: float, cy: float, r: float, z: int, rot: float, amp: float = 2.5):
    t = np.linspace(0.0, 2.0 * math.pi, 8 * z + 1)
    rr = r + amp * np.sign(np.sin(z * (t + rot))) * 0.5
    return cx + rr * np.cos(t), cy + rr * np.sin(t)


def render_frame(rd: Renderer, env) -> np.ndarray:
    ax = rd.ax_gear
    ax.clear()
    ax.set_aspect("equal")
    ax.axis("off")
    x = env.state.copy()
    x[[1, 2, 4, 5]] -= env.plant.zero[:4]  # vibration about the loaded rest position
    mag = 2e3  # exaggeration of the bearing displacements (drawn in mm: 1 um -> 2 mm)
    phase = 2.0 * math.pi * env.mesh_phase
    c1 = (-rd.a / 2 + x[1] * 1e3 * mag, x[2] * 1e3 * mag)
    c2 = (rd.a / 2 + x[4] * 1e3 * mag, x[5] * 1e3 * mag)
    ax.plot(*_gear_outline(*c1, rd.r1, rd.z1, phase / rd.z1), color="tab:blue", lw=0.8)
    ax.plot(*_gear_outline(*c2, rd.r2, rd.z2, -phase / rd.z2 + math.pi / rd.z2), color="tab:orange", lw=0.8)
    for (cx, cy), f in zip((c1, c2), (env.plant.u4[1], env.plant.u4[3]), strict=True):
        ax.plot([cx], [cy], "k+", ms=8)
        if f:
            ax.annotate(
                "",
                xy=(cx, cy + 20 * f / env.force_limit),
                xytext=(cx, cy),
                arrowprops={"arrowstyle": "->", "color": "red"},
            )
    ax.set_xlim(-rd.a / 2 - rd.r1 - 10, rd.a / 2 + rd.r2 + 10)
    ax.set_ylim(-rd.r2 - 10, rd.r2 + 10)
    ax.set_title(f"Omega = {env.excitation_frequency:.2f}, sample {env.sample_index}", fontsize=8)
    hist = np.array(env._history) if env._history else np.zeros((0, len(env.sensors)))
    for i, line in enumerate(rd.lines):
        line.set_data(np.arange(hist.shape[0]), hist[:, i] if hist.size else [])
    if hist.size:
        m = max(float(np.abs(hist).max()), 1e-3)
        rd.ax_sig.set_ylim(-1.1 * m, 1.1 * m)
    rd.canvas.draw()
    return np.asarray(rd.canvas.buffer_rgba())[..., :3].copy()
