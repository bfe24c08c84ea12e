"""Gain scheduling by the tachometer speed: a bank of adaptive filters, one per speed of a grid.

Under tachometer-synchronous sampling the secondary path *in samples* changes with the
speed (the sample time is a fixed fraction of the mesh period): identified at ``Omega = 0.52``
its order-1 gain is ``+3.9`` b_c per force unit, at 0.8 it is ``-1.6`` (a phase error of
about 180 degrees), and the settings tuned at one speed do not suit another. What a
practitioner does for a run-up: identify the path at a grid of speeds beforehand, keep the
tuned settings of the nearest tuned speed with each, and let the tachometer pick the
filter of the nearest grid speed while running. :class:`SpeedScheduled` is that bank:

- every filter of the bank runs with back-calculation anti-windup (:data:`MEMBER_ANTI_WINDUP`,
  unless ``anti_windup`` is given): the weights handed from one to the next stay a force the actuator
  can apply;
- ``prepare(env)`` builds, for every grid speed ``s`` within the speed range of the env's
  schedule (``excitation_frequency``; the start speed alone without one), the controller
  ``controller`` on a copy of the env at the constant speed ``s`` (preset ``"standard"`` at
  the tuned frequency nearest ``s``, :func:`controllers.make`) and identifies its path there;
- every ``segment_periods`` mesh periods the speed the env reports picks the active filter;
  at a switch the new filter takes over the old one's state (tap lines, step sizes) and the
  weights of each set that mean the same force in both (the notch at the same mesh orders, the
  broadband taps on the same reference); a set that does not fit starts from zero (a
  re-convergence). Each filter keeps its own path model and the filtered references made with it.

At a constant speed the bank is the one filter of that speed: the same actions and records while it does not
clip (anti-windup acts on clipped samples only).
``speed_step`` is the grid spacing in ``Omega``; the grid holds the start speed (the env's
``excitation_frequency``, the schedule's value at time 0) and its multiples of ``speed_step`` away.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .base import Controller
from .evaluation import EpisodeRecord, compiled_env
from .identification.over_speed import speed_range

__all__ = ["SpeedScheduled", "current_speed", "constant_copy"]


def current_speed(env) -> float:
    """The speed the tachometer reads: the scheduled ``excitation_frequency`` now, else the constant one."""
    base = env.unwrapped
    values = base.schedule_values() if hasattr(base, "schedule_values") else {}
    return float(values.get("excitation_frequency", base.excitation_frequency))


def constant_copy(env, speed: float):
    """A new env with ``env``'s settings at the constant speed ``speed`` (the other scheduled values as now)."""
    from gear_env.env import GearVibrationEnv

    cfg = env.unwrapped.config
    changes: dict[str, Any] = {"excitation_frequency": float(speed)}
    if getattr(cfg, "schedule", None):
        now = env.unwrapped.schedule_values()
        rest = {k: [(0.0, float(v))] for k, v in now.items() if k != "excitation_frequency"}
        changes["schedule"] = rest or None
    return GearVibrationEnv(cfg.replace(**changes))


class SpeedScheduled(Controller):
    """A bank of ``controller`` filters on a speed grid, switched by the tachometer (module docstring)."""

    name = "scheduled"  # registered as "vsmfxlms-scheduled" (controller="vsmfxlms")

    def __init__(
        self, env=None, controller: str = "vsmfxlms", speed_step: float = 0.05, segment_periods: int = 5, **kwargs
    ):
        if env is None or not hasattr(env, "unwrapped"):
            raise ValueError("env is required: pass the GearVibrationEnv to control")
        if not (isinstance(speed_step, (int, float)) and 0.0 < speed_step <= 10.0):
            raise ValueError(f"speed_step = {speed_step!r} is invalid: give a speed spacing in (0, 10]")
        if isinstance(segment_periods, bool) or not isinstance(segment_periods, int) or segment_periods < 1:
            raise ValueError(f"segment_periods = {segment_periods!r} is invalid: give an integer >= 1")
        base = env.unwrapped
        super().__init__(len(base.actuators))
        self.env_unwrapped = base
        self.controller, self.speed_step = controller, float(speed_step)
        self.kwargs = _member_kwargs(controller, kwargs)
        self.segment = segment_periods * base.system.samples_per_mesh
        self.bank: dict[int, Controller] = {}
        self.active: int | None = None
        self.diverged = False
        self.switches = 0

    # -- the bank ------------------------------------------------------------------------------
    def _grid_index(self, speed: float) -> int:
        return int(round((speed - self.env_unwrapped.excitation_frequency) / self.speed_step))

    def grid_speed(self, k: int) -> float:
        """Grid speed ``k``: the start speed plus ``k`` steps (the start speed itself is on the grid)."""
        return round(max(0.05, self.env_unwrapped.excitation_frequency + k * self.speed_step), 9)

    def _member(self, k: int) -> Controller:
        """The filter of grid speed ``k`` (built and identified on first use)."""
        if k not in self.bank:
            import controllers

            copy = constant_copy(self.env_unwrapped, self.grid_speed(k))
            with warnings.catch_warnings():  # a grid speed is off the tuned frequencies: by design
                warnings.simplefilter("ignore", UserWarning)
                member = controllers.make(self.controller, env=copy, **self.kwargs)
            if hasattr(member, "prepare"):
                member.prepare(copy, None)
            self.bank[k] = member
        return self.bank[k]

    def _prepare(self, env, seed: int | None) -> dict[str, Any]:
        lo, hi = speed_range(env if env is not None else self.env_unwrapped)
        cost: dict[str, Any] = {"speeds": 0}
        for k in range(self._grid_index(lo), self._grid_index(hi) + 1):
            member = self._member(k)
            cost["speeds"] += 1
            for key, v in getattr(member, "prepared_cost", {}).items():
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    cost[key] = cost.get(key, 0) + v
        return cost

    def _switch(self, env) -> Controller:
        """The filter of the speed ``env`` reports now; hands the state over at a switch."""
        k = self._grid_index(current_speed(env))
        new = self._member(k)
        if self.active is not None and k != self.active:
            _hand_over(self.bank[self.active], new)
            self.switches += 1
        self.active = k
        return new

    # -- policy protocol -------------------------------------------------------------------------
    def _reset(self) -> None:
        super()._reset()
        for member in self.bank.values():
            member.reset()
        self.active, self.diverged, self.switches, self._count = None, False, 0, 0

    def _predict(self, observation: np.ndarray) -> np.ndarray:
        count = getattr(self, "_count", 0)
        member = self._switch(self.env_unwrapped) if count % self.segment == 0 else self.bank[self.active]
        self._count = count + 1
        action = member._predict(observation)
        self.diverged = self.diverged or bool(getattr(member, "diverged", False))
        return action

    def rollout_compiled(self, env, n_samples: int, first_obs: np.ndarray, **kw: Any) -> EpisodeRecord:
        """The episode in segments of ``segment_periods`` mesh periods, each a member's compiled loop."""
        base = compiled_env(env, n_samples)
        parts: list[EpisodeRecord] = []
        done, t_wall = 0, 0.0
        while done < n_samples:
            member = self._switch(base)
            m = min(self.segment, n_samples - done)
            obs = first_obs if done == 0 else base.plant.obs.copy()
            rec = member.rollout_compiled(base, m, obs, **kw)
            parts.append(rec)
            done += rec.n_done
            t_wall += rec.wall_s
            self.diverged = self.diverged or bool(getattr(member, "diverged", False))
            if rec.n_done < m or base.diverged:
                break
        self._started = True
        cat = [np.concatenate([getattr(p, f) for p in parts]) for f in ("states", "phases", "observations", "forces")]
        last = parts[-1]
        return EpisodeRecord(*cat, base.diverged, int(n_samples), t_wall, last.sample_time, last.samples_per_mesh)

    @property
    def info(self) -> dict[str, Any]:
        return {
            "diverged": self.diverged,
            "switches": self.switches,
            "speeds": sorted(self.grid_speed(k) for k in self.bank),
        }


# back-calculation anti-windup of the bank's adaptive filters (controllers.kernel.rules.anti_windup_update): the
# share of a filter's clipped excess taken out of its weights per clipped sample
MEMBER_ANTI_WINDUP = 1.0


def _member_kwargs(controller: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    """The keywords of every filter of the bank: ``kwargs`` over :data:`MEMBER_ANTI_WINDUP` for an adaptive filter.

    Over a ramp a filter meets speeds where its path model is poor (on the paper rig's run-down the FIR models
    identified 0.05 apart in the chaotic range near 2.35 differ in the sign of their first taps) and runs into the
    force limit; without anti-windup its weights then integrate the clipped part past anything the actuator can
    apply until the divergence guard stops the bank, and the next filter would inherit them. With it the clipped
    part is taken out of the weights, and the bank recovers when the next filter takes over. Where no filter
    clips the bank is unchanged (at a constant speed it is its one filter).
    """
    from .fxlms import AdaptiveFilterController
    from .registry import _factory

    factory = _factory(controller)
    cls = getattr(factory, "func", factory)
    if isinstance(cls, type) and issubclass(cls, AdaptiveFilterController):
        return {"anti_windup": MEMBER_ANTI_WINDUP, **kwargs}
    return dict(kwargs)


# never handed over: the path model and the filtered references made with it (each filter keeps its own
# and builds its own), and the divergence flags (a filter whose guard stopped it is restarted by the next
# one, from the zeroed weights; the bank reports that it happened)
_OWN_FIELDS = ("sh", "r", "diverged", "model_diverged")
# weight sets: handed over only where they mean the same force in both filters (:func:`_weights_fit`)
_BROADBAND_FIELDS = ("wb", "wb_prev")
_NOTCH_FIELDS = ("wn", "wn_prev")


def _weights_fit(old: Controller, new: Controller) -> tuple[bool, bool]:
    """``(broadband, notch)``: whether ``old``'s weights of each set are a force command of ``new``'s.

    The notch weights are the sine and cosine amplitudes of the force at each mesh order: they fit
    where both filters act at the same orders. The broadband weights are taps on the reference
    signal: they fit where both use the same reference (the measured error, the internal-model
    disturbance or the transmission error) with the same number of taps. Two filters tuned at
    different speeds may differ there (the presets use the internal-model reference at one speed
    and the measured error at another): taps on one reference applied to the other are a
    different filter, and such a hand-over stopped the bank by its guard on the realistic run-up.
    """
    a, b = getattr(old, "settings", None), getattr(new, "settings", None)
    if a is None or b is None:
        return False, False
    ba, bb = a.broadband, b.broadband
    broadband = ba is not None and bb is not None and ba == bb
    na, nb = getattr(old, "orders", None), getattr(new, "orders", None)
    notch = (
        a.notch is not None
        and b.notch is not None
        and na is not None
        and nb is not None
        and np.array_equal(np.asarray(na), np.asarray(nb))
    )
    return broadband, notch


def _hand_over(old: Controller, new: Controller) -> None:
    """Start ``new`` from ``old``'s kernel state: every field whose shape agrees, except :data:`_OWN_FIELDS`.

    The weights of a set go over only where they fit (:func:`_weights_fit`), else that set starts
    from zero (a short re-convergence). Fields of another shape (a tap line of another length)
    start from ``new``'s reset values.
    """
    new.reset()
    a, b = getattr(old, "_state", None), getattr(new, "_state", None)
    if a is None or b is None:
        return
    broadband, notch = _weights_fit(old, new)
    skip = set(_OWN_FIELDS)
    if not broadband:
        skip.update(_BROADBAND_FIELDS)
    if not notch:
        skip.update(_NOTCH_FIELDS)
    for f in a._fields:
        if f in skip:
            continue
        pairs = _arrays(getattr(a, f), getattr(b, f))
        if all(x.shape == y.shape and x.dtype == y.dtype for x, y in pairs):  # a tap line: both or neither
            for x, y in pairs:
                np.copyto(y, x)
    new._started = True


def _arrays(x, y) -> list[tuple[np.ndarray, np.ndarray]]:
    """Pairs of arrays of two record fields (a tap line is two arrays)."""
    if isinstance(x, np.ndarray):
        return [(x, y)]
    return list(zip(x, y, strict=True))
