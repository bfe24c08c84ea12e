"""Augmented Random Search (sb3-contrib's ``ARS``) with every candidate run in the batched env.

``gear-train --algo ars`` trains a LINEAR policy (``LinearPolicy``: ``a = clip(W x, -1, 1)`` on
the features of :class:`controllers.rl.features.FeatureBuilder`) by direct policy search. ARS
draws ``n_delta`` directions ``d`` in the weight space, runs the ``2 n_delta`` candidates
``W +- delta_std d`` and steps ``W`` along the return differences (sb3-contrib's update).

:class:`GearARS` runs all candidates of an update at once: per training frequency one
:class:`gear_env.vector.GearVibrationVectorEnv` with one row per candidate (one compiled call per
sample), the features built for every row by :class:`BatchFeatures` (the arithmetic of
``FeatureBuilder``, vectorised; ``tests/test_rl_ars.py`` checks them equal), the same start for
every candidate (one seed per update, drawn from the model's seeded generator: common random
numbers, so the return differences are the policy's). A candidate's return is the benchmark's
score on the normalised reward (:mod:`gear_env.reward`: bearing vibration over its uncontrolled
level, transmission error above it, force cost; with ``features.reward_sensors`` the vibration of
those sensors only, :class:`gear_train.envs.SensorSubsetReward`)::

    return = -mean_f 10 log10(mean cost per step over the last score_steps samples at frequency f)

so each frequency counts by its dB, as the benchmark and ``--keep best`` count it. With
``score="orders"`` the vibration term of that cost is the mesh-order content instead
(:func:`order_power`: each vibration sensor's least-squares lines at mesh orders ``1..score_orders``
over the scored samples, their power over that of one more row run uncontrolled), with the
transmission-error and force terms as before: the cost then counts the gear whine the benchmark's
``housing_acc_orders_change_db`` scores, not the broadband rest that dominates the housing's total at
some speeds. ``score="orders+total"`` takes the geometric mean of the orders cost and the total one, so
its dB is the mean of the two (the benchmark's housing columns at mesh orders and in total): the orders
alone let a candidate buy a quieter whine with a broadband rise. With
``speed_ramps`` (``[[from, to], ...]``, e.g. the run-up 0.4 -> 2.6 and the run-down) every update also
runs each ramp (:func:`ramp_schedule`: the speed changes linearly over the episode, read by the
candidates live, as the deployed controller reads the tachometer) with one more row uncontrolled, and
the ramp counts like a frequency, by the mean over its segments of the candidate's cost over the
uncontrolled row's in dB (the scenario benchmark's group-mean change); ``ramps_per_update`` runs
that many of the ramps per update, in turn (None: all). With ``speed_rates`` (Omega per second, at a fixed
``sample_rate``) every training frequency is also run once per rate with the speed passing through it at
that rate and the drive's inertia torque on the load (:func:`passing_schedule`): what a run-up or run-down
at that rate does to the gear at that speed, scored and credited as the frequency is. The model is
an ordinary ``sb3_contrib.ARS`` model (``model.zip``), loaded for deployment by
:class:`controllers.rl.policy.RLController`.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from sb3_contrib import ARS

from controllers.rl.features import FeatureConfig
from gear_env.config import EnvConfig
from gear_env.vector import GearVibrationVectorEnv

from .ars_progress import PROGRESS_COLUMNS, training_progress, trim_progress
from .band_credit import CREDITS, band_credit_step, column_groups, task_weights
from .batch_features import BatchFeatures
from .envs import SensorSubsetReward, shaped_reward

__all__ = ["GearARS", "BatchFeatures", "CandidateRunner", "PROGRESS_COLUMNS", "training_progress", "trim_progress"]


RAMP_SEGMENTS = 10  # a ramp episode is scored in this many equal segments, the first (switch-on) left out
RAMP_SETTINGS = {"schedule_time": "mesh_periods", "speed_change": "sweep"}  # env settings of ramp_schedule's tables
FIXED_RATE_RAMP_SETTINGS = {"schedule_time": "seconds", "speed_change": "sweep"}  # the same at a fixed sample rate


def ramp_schedule(
    a: float, b: float, episode_steps: int, samples_per_mesh: int, sample_rate: float | None = None
) -> dict[str, Any]:
    """The speed schedule of a training ramp ``a -> b``: linear from the end of the first scoring segment
    to the start of the last. Its times are mesh periods when the sampling is tachometer-synchronous
    (``sample_rate`` None: sample ``n`` is period ``n / spm``, :data:`RAMP_SETTINGS`), seconds at a fixed
    ``sample_rate`` (Hz; sample ``n`` is at ``n / sample_rate``, :data:`FIXED_RATE_RAMP_SETTINGS`).

    A ramp over an episode of a few hundred samples is a frequency sweep, far faster than a drive
    could turn the gears (``speed_change="sweep"``, no inertia torque)."""
    span = episode_steps / samples_per_mesh if sample_rate is None else episode_steps / float(sample_rate)
    t0, t1 = span / RAMP_SEGMENTS, span * (1.0 - 1.0 / RAMP_SEGMENTS)
    return {"excitation_frequency": [(0.0, float(a)), (t0, float(a)), (t1, float(b))]}


def passing_schedule(frequency: float, rate: float, episode_steps: int, sample_rate: float) -> dict[str, Any]:
    """The env settings of a training episode whose speed passes through ``frequency`` at ``rate`` (Omega
    per second): linear over the episode's ``episode_steps / sample_rate`` seconds, centred on ``frequency``,
    with the drive supplying the inertia torque (``speed_change="driven"``), as on a run-up or run-down."""
    half = 0.5 * float(rate) * episode_steps / float(sample_rate)
    start, end = float(frequency) - half, float(frequency) + half
    return {
        "excitation_frequency": start,
        "schedule": {"excitation_frequency": [(0.0, start), (episode_steps / float(sample_rate), end)]},
        "schedule_time": "seconds",
        "speed_change": "driven",
    }


SCORES = ("total", "orders", "orders+total")  # what a fixed-frequency candidate's vibration term measures (docstring)


def order_power(signals: np.ndarray, phase: np.ndarray, orders: int) -> np.ndarray:
    """The power of the mesh-order lines ``1..orders`` of ``signals`` (rows, samples, channels).

    Per row and channel a least-squares fit of ``c_0 + sum_h a_h sin(h phi) + b_h cos(h phi)`` on the
    mesh phase ``phase`` (rows, samples), and ``sum_h (a_h^2 + b_h^2) / 2``: shape (rows, channels).
    A fit, not a discrete Fourier sum, because a scored window is not a whole number of mesh periods.
    """
    phase = np.asarray(phase, dtype=np.float64)
    h = np.arange(1, orders + 1, dtype=np.float64)
    arg = phase[..., None] * h
    basis = np.concatenate([np.ones((*phase.shape, 1)), np.sin(arg), np.cos(arg)], axis=-1)
    gram = np.einsum("rtp,rtq->rpq", basis, basis)
    rhs = np.einsum("rtp,rtc->rpc", basis, np.asarray(signals, dtype=np.float64))
    coef = np.linalg.solve(gram, rhs)
    return 0.5 * (coef[:, 1:] ** 2).sum(axis=1)


class CandidateRunner:
    """One vector env per task, ``n_rows`` candidates each; :meth:`costs` runs one episode of each.

    The tasks are the ``frequencies``, then each frequency again per rate of ``speed_rates`` (Omega per
    second, :func:`passing_schedule`; needs a fixed ``sample_rate``); ``self.frequencies`` lists each
    task's frequency, ``self.rates`` its rate (0: constant speed).

    ``score="orders"``: the fixed-frequency envs get one more row run uncontrolled, whose mesh-order power
    normalises the candidates' (:meth:`costs`); ``score_orders``: the highest mesh order counted.

    ``speed_ramps`` (``[(from, to), ...]``): one more vector env per ramp, whose speed is scheduled
    (:func:`ramp_schedule`), with one more row run uncontrolled (zero action) as the reference; the
    candidates read the speed live (:meth:`BatchFeatures.set_speed`, from the rows' infos).
    """

    def __init__(
        self,
        frequencies: list[float],
        n_rows: int,
        episode_steps: int,
        score_steps: int,
        features: FeatureConfig,
        env_kwargs: dict[str, Any],
        speed_ramps: list[tuple[float, float]] | None = None,
        score: str = "total",
        score_orders: int = 3,
        speed_rates: list[float] | None = None,
    ) -> None:
        if not 1 <= score_steps <= episode_steps:
            raise ValueError(f"score_steps = {score_steps} must be in [1, max_episode_steps = {episode_steps}]")
        if score not in SCORES:
            raise ValueError(f"score = {score!r} is invalid: use one of {list(SCORES)}")
        if isinstance(score_orders, bool) or not isinstance(score_orders, int) or not 1 <= score_orders <= 20:
            raise ValueError(f"score_orders = {score_orders!r} is invalid: give the highest mesh order, 1..20")
        if score != "total" and 2 * score_orders + 1 > score_steps:
            raise ValueError(f"score = {score!r} fits {2 * score_orders + 1} coefficients: score_steps must be more")
        self.score, self.score_orders = score, score_orders
        rows = n_rows + int(score != "total")  # the uncontrolled row of the orders score
        rate = EnvConfig.from_kwargs(**env_kwargs).sample_rate
        rates = [float(r) for r in speed_rates or ()]
        if rates and rate is None:
            raise ValueError("speed_rates needs a fixed sample_rate (e.g. --rig realistic): its ramps are in seconds")
        tasks = [(float(f), 0.0) for f in frequencies] + [(float(f), r) for r in rates for f in frequencies]
        self.envs = []
        for f, r in tasks:
            speed = {"excitation_frequency": f} if r == 0.0 else passing_schedule(f, r, episode_steps, rate)
            kwargs = {**env_kwargs, **speed, "max_episode_steps": None}
            self.envs.append(GearVibrationVectorEnv(rows, **kwargs))
        self.features = [BatchFeatures(features, v) for v in self.envs]
        spm = self.envs[0].envs[0].system.samples_per_mesh if self.envs else 20
        self.ramps = [
            GearVibrationVectorEnv(
                n_rows + 1,
                excitation_frequency=float(a),
                schedule=ramp_schedule(a, b, episode_steps, spm, rate),
                **(RAMP_SETTINGS if rate is None else FIXED_RATE_RAMP_SETTINGS),
                max_episode_steps=None,
                **env_kwargs,
            )
            for a, b in (speed_ramps or ())
        ]
        self.ramp_features = [BatchFeatures(features, v) for v in self.ramps]
        names = features.reward_sensors  # the vibration term over these sensors only (gear_train.envs)
        self.sensor_rewards = {
            id(v): SensorSubsetReward(v.envs[0], names) for v in (*self.envs, *self.ramps) if names is not None
        }
        self.n_rows, self.episode_steps, self.score_steps = n_rows, episode_steps, score_steps
        self.config = features
        self.frequencies, self.rates = [f for f, _ in tasks], [r for _, r in tasks]

    def costs(self, weights: np.ndarray, seed: int, on_step=None) -> np.ndarray:
        """Mean cost per step (-reward) over the last ``score_steps`` samples, shape (n_rows, n_tasks).

        ``weights`` (n_rows, J * F): each row's linear policy (``W`` row-major, as torch holds it).
        ``on_step()`` is called after every batched step. A diverged row keeps its last reward.
        """
        out = np.empty((self.n_rows, len(self.envs)))
        orders = self.score != "total"
        if orders:
            w = np.asarray(weights, dtype=np.float32)
            weights = np.concatenate([w, np.zeros((1, w.shape[1]), dtype=np.float32)])  # the uncontrolled row
        for i, (venv, fb) in enumerate(zip(self.envs, self.features, strict=True)):
            record = [] if orders else None
            rewards = self._episode(venv, fb, weights, seed, on_step, uncontrolled_last=orders, record=record)
            total = np.zeros(rewards.shape[0])
            for k in range(self.episode_steps - self.score_steps, self.episode_steps):
                total += rewards[:, k]
            cost = -total / self.score_steps
            out[:, i] = self._order_cost(venv, cost, np.stack(record, axis=1))[:-1] if orders else cost
        return out

    def _order_cost(self, venv, cost: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """``cost`` (rows) with its vibration term replaced by the mesh-order power over the uncontrolled
        (last) row's; ``obs`` (rows, score_steps, n_obs): the scored raw observations."""
        env = venv.envs[0]
        k = len(env.sensors)
        subset = self.sensor_rewards.get(id(venv))
        index = np.arange(k) if subset is None else subset.index
        levels = env.reward_levels
        mean, square = levels[:k][index], levels[k : 2 * k][index]
        weight = float(env.config.normalised_reward_weights[0])
        e = obs[:, :, index]
        vibration = weight * ((e - mean) ** 2 / square).mean(axis=(1, 2))
        rest = np.maximum(cost - vibration, 0.0)  # the transmission-error and force terms
        phase = np.arctan2(obs[:, :, k], obs[:, :, k + 1])
        power = order_power(e, phase, self.score_orders)
        ratio = power / np.maximum(power[-1], 1e-300)
        orders = weight * ratio.mean(axis=1) + rest
        if self.score == "orders+total":  # the geometric mean: its dB is the mean of the two costs' dB
            return np.sqrt(orders * np.maximum(cost, 1e-300))
        return orders

    def ramp_db(self, weights: np.ndarray, seed: int, on_step=None, which=None) -> np.ndarray:
        """Per ramp (of ``which``, indices; None: all), the mean over its scored segments of
        ``10 log10`` (candidate's mean cost / the uncontrolled row's), shape (n_rows, n_ramps run)."""
        which = range(len(self.ramps)) if which is None else list(which)
        out = np.empty((self.n_rows, len(which)))
        w = np.asarray(weights, dtype=np.float32)
        w = np.concatenate([w, np.zeros((1, w.shape[1]), dtype=np.float32)])  # the uncontrolled row
        for i, r in enumerate(which):
            venv, fb = self.ramps[r], self.ramp_features[r]
            cost = -self._episode(venv, fb, w, seed, on_step, uncontrolled_last=True)
            seg = cost[:, : cost.shape[1] // RAMP_SEGMENTS * RAMP_SEGMENTS].reshape(cost.shape[0], RAMP_SEGMENTS, -1)
            seg = np.maximum(seg.mean(axis=2), 1e-12)[:, 1:]
            out[:, i] = (10.0 * np.log10(seg[:-1] / seg[-1])).mean(axis=1)
        return out

    def _episode(self, venv, fb, weights, seed, on_step, uncontrolled_last: bool = False, record=None) -> np.ndarray:
        """The shaped rewards (rows, episode_steps) of one episode of every row's linear policy.

        ``record`` (a list): gets the raw observations (rows, n_obs) of the last ``score_steps`` samples."""
        n = venv.num_envs
        w = np.asarray(weights, dtype=np.float32).reshape(n, fb.j, -1)
        live = venv.envs[0].config.schedule is not None
        obs, info = venv.reset(seed=[int(seed)] * n)
        subset = self.sensor_rewards.get(id(venv))
        if subset is not None:
            subset.bind(venv.envs[0].reward_levels)
        if live:
            fb.set_speed(info["excitation_frequency"], info["sample_time"])
        x = fb.reset(obs)
        rewards = np.empty((n, self.episode_steps))
        alive, last = np.ones(n, dtype=bool), np.zeros(n)
        for k in range(self.episode_steps):
            a = np.clip(np.einsum("pf,pjf->pj", x, w), -1.0, 1.0)
            act = fb.env_actions(a)
            if uncontrolled_last:
                act[-1] = 0.0
            obs, r, terminated, _, info = venv.step(act)
            if subset is not None:
                r = subset(obs, r, terminated)
            r = np.where(alive, shaped_reward(self.config, r, a), last)
            last, alive = r, alive & ~terminated
            rewards[:, k] = r
            if record is not None and k >= self.episode_steps - self.score_steps:
                record.append(np.asarray(obs, dtype=np.float64))
            if live:
                fb.set_speed(info["excitation_frequency"], info["sample_time"])
            x = fb.step(obs, a)
            if on_step is not None:
                on_step()
        return rewards

    def close(self) -> None:
        for v in (*self.envs, *self.ramps):
            v.close()


def db_return(costs: np.ndarray) -> np.ndarray:
    """``-mean_f 10 log10(cost_f)``: the candidates' return (module docstring)."""
    return -10.0 * np.log10(np.maximum(costs, 1e-12)).mean(axis=1)


class GearARS(ARS):
    """sb3-contrib's ARS whose candidates run in :class:`CandidateRunner` (module docstring).

    ``score_steps``: the samples at the end of each candidate episode that are scored (None: all),
    so the transient of switching the candidate on is not scored. ``learning_rate_final`` and
    ``delta_std_final`` (None: constant): the step size and the exploration noise fall linearly
    from ``learning_rate`` / ``delta_std`` to these over the training steps, so that the search
    can settle on a cancellation that needs its weights to a per cent. ``score`` / ``score_orders``:
    :class:`CandidateRunner`'s (``"orders"``: the fixed-frequency costs count the vibration sensors'
    mesh orders ``1..score_orders``). ``credit``: ``"joint"`` (sb3-contrib's update, every weight along the
    mean return) or ``"bands"`` (each speed band's columns along the return at its own speeds,
    :mod:`gear_train.band_credit`). ``speed_rates``: :class:`CandidateRunner`'s. Call :meth:`attach` before
    ``learn``; without it ARS evaluates one candidate after another on its own env.
    """

    def __init__(
        self,
        policy,
        env,
        score_steps: int | None = None,
        speed_ramps: list | None = None,
        ramps_per_update: int | None = None,
        learning_rate_final: float | None = None,
        delta_std_final: float | None = None,
        score: str = "total",
        score_orders: int = 3,
        credit: str = "joint",
        speed_rates: list | None = None,
        **kwargs: Any,
    ) -> None:
        from stable_baselines3.common.utils import LinearSchedule

        if credit not in CREDITS:
            raise ValueError(f"credit = {credit!r} is invalid: use one of {list(CREDITS)}")

        for key, final in (("learning_rate", learning_rate_final), ("delta_std", delta_std_final)):
            if final is not None:
                start = kwargs.get(key, {"learning_rate": 0.02, "delta_std": 0.05}[key])
                kwargs[key] = LinearSchedule(float(start), float(final), 1.0)
        self.score_steps = score_steps
        self.speed_ramps = [tuple(float(v) for v in r) for r in speed_ramps or ()]
        self.ramps_per_update = ramps_per_update
        self.speed_rates = [float(r) for r in speed_rates or ()]
        self.score, self.score_orders = score, score_orders
        self.credit = credit
        self._task_returns: np.ndarray | None = None  # the last update's returns per task (band_credit)
        self._column_groups: np.ndarray | None = None
        self.runner: CandidateRunner | None = None
        self.progress_path: Path | None = None  # training_progress's CSV (gear-train sets it), one row per update
        self._clock_start = time.perf_counter()
        self._stopped = False
        super().__init__(policy, env, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "runner", "_task_returns", "_column_groups"]

    def attach(self, frequencies, episode_steps: int, features: FeatureConfig, env_kwargs) -> None:
        """Run the candidates at ``frequencies``, episodes of ``episode_steps`` samples (batched)."""
        if self.policy.net_arch:
            raise ValueError("the batched ARS runs a linear policy: use policy LinearPolicy")
        if self.credit == "bands" and not features.speed_bands:
            raise ValueError("credit = 'bands' needs features.speed_bands: without bands every column is shared")
        score = episode_steps if self.score_steps is None else int(self.score_steps)
        n_actions = int(np.prod(self.action_space.shape))
        self.runner = CandidateRunner(
            list(frequencies),
            self.pop_size,
            episode_steps,
            score,
            features,
            env_kwargs,
            self.speed_ramps,
            self.score,
            self.score_orders,
            self.speed_rates,
        )
        n_sensors = len((*self.runner.envs, *self.runner.ramps)[0].envs[0].sensors)
        # per feature column: its band (band_credit)
        self._column_groups = column_groups(features, self.n_params // n_actions, n_sensors, n_actions)

    def evaluate_candidates(self, candidate_weights: th.Tensor, callback, async_eval) -> th.Tensor:
        if self.runner is None:
            return super().evaluate_candidates(candidate_weights, callback, async_eval)
        seed = int(th.randint(0, 2**31 - 1, (1,)).item())
        callback.on_rollout_start()

        def on_step() -> None:
            self.num_timesteps += self.pop_size
            if not callback.on_step():
                self._stopped = True

        weights = candidate_weights.cpu().numpy()
        costs = self.runner.costs(weights, seed, on_step)
        returns = db_return(costs)
        task_returns = -10.0 * np.log10(np.maximum(costs, 1e-12))
        if self.runner.ramps:  # each ramp counts as a frequency does: by its dB
            ramp_db = self.runner.ramp_db(weights, seed, on_step, self._ramps_now())
            n_f, n_r = costs.shape[1], ramp_db.shape[1]
            returns = (n_f * returns - ramp_db.sum(axis=1)) / (n_f + n_r)
            task_returns = np.concatenate([task_returns, -ramp_db], axis=1)
            self.logger.record("rollout/ramp_db", float(ramp_db.mean()))
        self._task_returns = task_returns
        self.ep_info_buffer = []
        self._mimic_monitor_wrapper(returns, np.full(self.pop_size, self.runner.episode_steps))
        self.logger.record("rollout/best_db", float(-returns.max()))
        if self.progress_path is not None:
            training_progress(self.progress_path, self, returns, ramp_db if self.runner.ramps else None)
        callback.on_rollout_end()
        return th.as_tensor(returns, dtype=th.float32, device=self.device)

    def _ramps_now(self) -> list[int]:
        """The ramps this update runs: ``ramps_per_update`` of them in turn (None: all)."""
        n = len(self.runner.ramps)
        k = n if self.ramps_per_update is None else min(int(self.ramps_per_update), n)
        return [(self._n_updates * k + i) % n for i in range(k)]

    def learn(self, total_timesteps: int, callback=None, log_interval: int = 1, tb_log_name: str = "ARS",
              reset_num_timesteps: bool = True, async_eval=None, progress_bar: bool = False):  # fmt: skip
        """ARS's loop, which also stops when a callback returns False (the time budget)."""
        total, callback = self._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        callback.on_training_start(locals(), globals())
        self._stopped = False
        self._clock_start = time.perf_counter()
        while self.num_timesteps < total and not self._stopped:
            self._update_current_progress_remaining(self.num_timesteps, total)
            if self.credit == "bands" and self.runner is not None:
                self._band_credit_update(callback)
            else:
                self._do_one_update(callback, async_eval)
            if log_interval is not None and self._n_updates % log_interval == 0:
                self.dump_logs()
        callback.on_training_end()
        return self

    def _band_credit_update(self, callback) -> None:
        """One ARS update (the same directions, candidates and rollouts) stepped with per-band credit
        (:mod:`gear_train.band_credit`)."""
        delta_std = self.delta_std_schedule(self._current_progress_remaining)
        learning_rate = self.lr_schedule(self._current_progress_remaining)
        deltas = th.normal(mean=0.0, std=1.0, size=(self.n_delta, self.n_params), device=self.device)
        candidates = th.cat([self.weights + deltas * delta_std, self.weights - deltas * delta_std])
        ramps = [self.speed_ramps[i] for i in self._ramps_now()] if self.runner.ramps else []
        with th.no_grad():
            self.evaluate_candidates(candidates, callback, None)
        n_actions = int(np.prod(self.action_space.shape))
        m = task_weights(self.runner.config, self.runner.frequencies, ramps)
        self.weights, size = band_credit_step(
            self.weights, deltas, self._task_returns, m, self._column_groups, n_actions, self.n_top, learning_rate
        )
        self.policy.load_from_vector(self.weights.cpu())
        self.logger.record("train/iterations", self._n_updates, exclude="tensorboard")
        self.logger.record("train/delta_std", delta_std)
        self.logger.record("train/learning_rate", learning_rate)
        self.logger.record("train/step_size", size)
        self._n_updates += 1
