"""``rgb_array`` frames: gear-pair schematic and live sensor traces (matplotlib, Agg).

The schematic is drawn in millimetres. The bearing displacements (vibration about the loaded
rest position, micrometres) are drawn enlarged ``DISPLACEMENT_MAGNIFICATION`` times, and each
actuator force is a red arrow on its bearing, ``FORCE_ARROW_MM`` long at the force limit. The
frame's legend shows both scales as bars.
"""

from __future__ import annotations

import math

import numpy as np

DISPLACEMENT_MAGNIFICATION = 1000.0  # drawn length / true length of a bearing displacement
FORCE_ARROW_MM = 40.0  # drawn length (mm of the schematic) of an actuator force at force_limit
_BAR_UM = 10.0  # the displacement scale bar: 10 um (drawn 10 mm long)
_FORCE_COLOR = "tab:red"


class Renderer:
    """One off-screen matplotlib figure, updated in place for every frame."""

    def __init__(self, env) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(6.4, 3.6), dpi=100)
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax_gear = self.fig.add_axes((0.0, 0.0, 0.5, 0.94))
        self.ax_sig = self.fig.add_axes((0.6, 0.14, 0.38, 0.76))
        g = env.params.geometry
        self.r1, self.r2 = g.pitch_radius_pinion * 1e3, g.pitch_radius_gear * 1e3
        self.z1, self.z2 = g.teeth_pinion, g.teeth_gear
        self.a = self.r1 + self.r2
        self.lines = [self.ax_sig.plot([], [], lw=1.0, label=name)[0] for name in env.sensors]
        self.ax_sig.set_xlabel("control samples (last 400)", fontsize=8)
        self.ax_sig.set_ylabel("sensor signal (observation units)", fontsize=8)
        self.ax_sig.tick_params(labelsize=7)
        self.ax_sig.legend(loc="upper right", fontsize=7)
        self.ax_sig.set_xlim(0, 400)

    def close(self) -> None:
        self.fig.clear()


def _gear_outline(cx: float, cy: float, r: float, z: int, rot: float, amp: float = 2.5):
    t = np.linspace(0.0, 2.0 * math.pi, 8 * z + 1)
    rr = r + amp * np.sign(np.sin(z * (t + rot))) * 0.5
    return cx + rr * np.cos(t), cy + rr * np.sin(t)


def _arrow(ax, x: float, y: float, dx: float, dy: float) -> None:
    props = {"arrowstyle": "-|>", "color": _FORCE_COLOR, "lw": 1.6, "mutation_scale": 9, "shrinkA": 0, "shrinkB": 0}
    ax.annotate("", xy=(x + dx, y + dy), xytext=(x, y), arrowprops=props)


def _legend(ax, rd: Renderer, force_limit: float, y: float) -> None:
    """Scale bars and keys under the schematic: displacement magnification, force arrows, rest positions."""
    x0 = -rd.a / 2 - rd.r1
    xt = x0 + FORCE_ARROW_MM + 4
    bar = _BAR_UM * 1e-3 * DISPLACEMENT_MAGNIFICATION
    ax.plot([x0, x0 + bar], [y, y], color="k", lw=2.5, solid_capstyle="butt")
    text = f"{_BAR_UM:g} \u00b5m: bearing displacements drawn \u00d7{DISPLACEMENT_MAGNIFICATION:g}"
    ax.text(xt, y, text, fontsize=7, va="center")
    _arrow(ax, x0, y - 11, FORCE_ARROW_MM, 0.0)
    text = f"{force_limit / 1e3:g} kN: actuator force (the limit)"
    ax.text(xt, y - 11, text, fontsize=7, va="center", color=_FORCE_COLOR)
    ax.plot([x0 + 4], [y - 22], "+", color="0.6", ms=7)
    ax.plot([x0 + 16], [y - 22], "k+", ms=9)
    ax.text(xt, y - 22, "bearing at rest / now", fontsize=7, va="center")


def _draw_gears(rd: Renderer, env) -> None:
    ax = rd.ax_gear
    ax.clear()
    ax.set_aspect("equal")
    ax.axis("off")
    x = env.state.copy()
    x[[1, 2, 4, 5]] -= env.plant.zero[:4]  # vibration about the loaded rest position
    mag = 1e3 * DISPLACEMENT_MAGNIFICATION  # m -> drawn mm
    phase = 2.0 * math.pi * env.mesh_phase
    rest = ((-rd.a / 2, 0.0), (rd.a / 2, 0.0))
    c1 = (rest[0][0] + x[1] * mag, x[2] * mag)
    c2 = (rest[1][0] + x[4] * mag, x[5] * mag)
    ax.plot(*_gear_outline(*c1, rd.r1, rd.z1, phase / rd.z1), color="tab:blue", lw=0.8)
    ax.plot(*_gear_outline(*c2, rd.r2, rd.z2, -phase / rd.z2 + math.pi / rd.z2), color="tab:orange", lw=0.8)
    u4 = env.plant.u4  # bearing forces [x1, y1, x2, y2], N
    for i, ((cx, cy), (rx, ry)) in enumerate(zip((c1, c2), rest, strict=True)):
        ax.plot([rx], [ry], "+", color="0.6", ms=7)  # the loaded rest position
        ax.plot([cx], [cy], "k+", ms=9)  # the bearing centre
        fx, fy = (FORCE_ARROW_MM * u4[2 * i + k] / env.force_limit for k in (0, 1))
        if fx:
            _arrow(ax, cx, cy, fx, 0.0)
        if fy:
            _arrow(ax, cx, cy, 0.0, fy)
    bottom = -rd.r2 - 8
    _legend(ax, rd, env.force_limit, bottom - 6)
    ax.set_xlim(-rd.a / 2 - rd.r1 - 6, rd.a / 2 + rd.r2 + 6)
    ax.set_ylim(bottom - 34, rd.r2 + 6)
    title = f"\u03a9 = {env.excitation_frequency:.2f}   sample {env.sample_index}"
    ax.set_title(title, fontsize=8, y=0.97)


def render_frame(rd: Renderer, env) -> np.ndarray:
    _draw_gears(rd, env)
    hist = np.array(env._history) if env._history else np.zeros((0, len(env.sensors)))
    for i, line in enumerate(rd.lines):
        line.set_data(np.arange(hist.shape[0]), hist[:, i] if hist.size else [])
    if hist.size:
        m = max(float(np.abs(hist).max()), 1e-3)
        rd.ax_sig.set_ylim(-1.1 * m, 1.1 * m)
    rd.canvas.draw()
    return np.asarray(rd.canvas.buffer_rgba())[..., :3].copy()
