"""A trained stable-baselines3 model as a :class:`controllers.base.Controller`.

``controllers.make("rl", env=env)`` loads the shipped model of the env's rig (:func:`default_model`
of :func:`gear_env.rig.rig_of`). On the paper's rig it is :data:`DEFAULT_MODEL`
(``controllers/rl/models/ars_warm_bands``): a linear policy trained by ARS (sb3-contrib,
:mod:`gear_train.ars`) on the normalised reward, first at the three standard frequencies
(``ars_speed``), then warm-started from it (:mod:`gear_train.warm_start`) at 0.4, 0.52, 1.05,
2.0 and 2.49 and on the run-up and run-down (``gear_train/config/ars_warm_bands.yaml``), observing
the sensors, the mesh-phase references banded in the tachometer's speed
(``features.speed_bands``) and the speed, as a residual on velocity feedback with gains
interpolated in the speed (:class:`controllers.rl.features.VelocityBase`). Under a scheduled speed
(a run-up, :mod:`gear_bench.scenarios`) the controller reads the tachometer every sample
(:func:`controllers.scheduled.current_speed`): the speed feature, the base's gain and its sample
time (the last sample's, ``T_mesh(Omega) / samples_per_mesh``) follow the speed.
On the realistic rig it is :data:`REALISTIC_MODEL` (``controllers/rl/models/ars_realistic_lines``):
trained on :func:`gear_env.rig.realistic_rig` (``gear-train --rig realistic``) from ``ars_realistic``
onto 22 speed bands over 0.4-2.6 with per-band credit (:mod:`gear_train.band_credit`), scored on the
housing accelerometers, its velocity-feedback base on the shaft probes ``y1, y2``.
``model_path=`` selects another model directory written by ``gear-train`` (``model.zip``,
``metadata.json`` and, when the model was trained with ``VecNormalize``, ``vecnormalize.npz``).
Each ``metadata.json`` holds the command, configuration, seed, steps, wall time and the measured
error-RMS reductions (``benchmark``: ``benchmarks/rl_eval.py``). :data:`ACROSS_MODEL` is the
same model (the name of the earlier across-frequency model).

The controller is called with RAW env observations, like every other controller. It rebuilds
the training observation pipeline (:class:`controllers.rl.features.FeatureBuilder` with the
configuration stored in ``metadata.json``, then the saved ``VecNormalize`` statistics) and
scales the policy's action by ``action_scale`` exactly as the training wrapper did. The
history (the last errors and actions) lives in the controller, one per env index of a batched
``predict`` (a lane, see :mod:`controllers.base`; the lanes share the SB3 model and the
normalisation statistics), and is cleared by ``reset()`` or a true ``episode_start``.

.. warning::
   ``model.zip`` holds pickled Python objects and loading it can execute arbitrary code.
   Load only model files you trust (the shipped one, or ones you trained yourself).
   ``metadata.json`` and ``vecnormalize.npz`` are plain data (``np.load`` with
   ``allow_pickle=False``).

A missing, damaged or inconsistent file of a model directory raises :class:`ModelFileError`
(a ``ValueError``) whose message names the file and the problem.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from gear_env.plant import TIME_SAMPLE

from ..base import Controller
from ..scheduled import current_speed
from .fast_policy import FastActor
from .features import FeatureBuilder, FeatureConfig, VelocityBase, env_action, speed_changes, tachometer

__all__ = [
    "RLController",
    "DEFAULT_MODEL",
    "ACROSS_MODEL",
    "ALGORITHMS",
    "ModelFileError",
    "load_sb3_model",
    "make_rl_controller",
    "model_fingerprint",
    "default_model",
    "REALISTIC_MODEL",
    "model_directory",
    "ars_model_files",
]

MODELS_DIR = Path(__file__).resolve().parent / "models"
DEFAULT_MODEL = MODELS_DIR / "ars_warm_bands"
ACROSS_MODEL = DEFAULT_MODEL
REALISTIC_MODEL = MODELS_DIR / "ars_realistic_lines"  # trained on gear_env.rig.realistic_rig (docs/rl.md)
ALGORITHMS = ("sac", "td3", "ppo", "ars")


def default_model(rig: str) -> Path:
    """The shipped model of rig ``rig`` (:data:`gear_env.rig.RIGS`): paper ``ars_warm_bands``, realistic
    ``ars_realistic_lines``."""
    if rig == "paper":
        return DEFAULT_MODEL
    if rig == "realistic":
        return REALISTIC_MODEL
    raise ValueError(f"rig {rig!r} is unknown: choose from paper, realistic")


def model_fingerprint(model_path=None) -> str:
    """A short hash of the model's files (``model.zip``, ``vecnormalize.npz``, ``features.json``):
    part of the benchmark's cache key, so a retrained or replaced model is never scored from an old result."""
    import hashlib

    path = DEFAULT_MODEL if model_path is None else Path(model_path)
    folder = path if path.is_dir() else path.parent
    h = hashlib.sha256()
    for name in ("model.zip", "vecnormalize.npz", "features.json"):
        f = folder / name
        if f.is_file():
            h.update(name.encode() + f.read_bytes())
    return h.hexdigest()[:16]


def _sb3():
    try:
        import stable_baselines3
        import torch  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("the RL baseline needs stable-baselines3 and torch: pip install gear-avc[rl]") from exc
    return stable_baselines3


class ModelFileError(ValueError):
    """A model directory's file is missing, damaged or inconsistent (the message names the file)."""


def make_rl_controller(env=None, model_path=None, **kwargs: Any) -> RLController:
    """Factory of ``"rl"`` (see :data:`controllers.registry.LAZY_FACTORIES`): imports torch now.

    Without ``model_path`` the model is the shipped one of ``env``'s rig (:func:`default_model` of
    :func:`gear_env.rig.rig_of`: ``ars_realistic_lines`` on the realistic rig), or the paper rig's without ``env``.
    """
    _sb3()
    if model_path is None and env is not None:
        from gear_env.rig import rig_of

        model_path = default_model(rig_of(env.unwrapped.config))
    return RLController(env=env, model_path=model_path, **kwargs)


def algorithm_class(name: str):
    """The class that loads a model of ``name`` (``"sac"``, ``"td3"``, ``"ppo"``: stable-baselines3's;
    ``"ars"``: sb3-contrib's ``ARS``, which loads the models that ``gear-train``'s batched ARS saves)."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}: choose from {list(ALGORITHMS)}")
    sb3 = _sb3()
    if name == "ars":
        try:
            from sb3_contrib import ARS
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise ImportError("an ARS model needs sb3-contrib: pip install gear-avc[rl]") from exc
        return ARS
    return {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}[name]


def load_sb3_model(algorithm: str, path: str | Path, device: str = "cpu"):
    """Load a stable-baselines3 model for inference. Executes pickled code: trusted files only.

    Learning-rate schedules and clip ranges (pickled callables) are replaced by constants,
    so a model saved by another Python version loads for prediction.
    """
    cls = algorithm_class(algorithm)
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: the model file does not exist")
    if not _complete_zip(path):
        raise ModelFileError(f"{path}: not a zip archive (truncated or not a stable-baselines3 model)")
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
            names = set(z.namelist())
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise ModelFileError(f"{path}: damaged zip archive ({exc})") from None
    if bad is not None:
        raise ModelFileError(f"{path}: damaged zip archive (member {bad!r} fails its CRC check)")
    missing = {"data", "policy.pth"} - names
    if missing:
        raise ModelFileError(f"{path}: not a stable-baselines3 model (no {sorted(missing)} in the archive)")
    custom = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    try:
        return cls.load(str(path), device=device, custom_objects=custom)
    except Exception as exc:  # SB3 and torch raise AssertionError, JSONDecodeError, UnpicklingError ...
        raise ModelFileError(
            f"{path}: cannot be loaded as a {algorithm.upper()} model ({type(exc).__name__}: {exc})"
        ) from exc


def _complete_zip(path: Path) -> bool:
    """A zip archive whose end-of-central-directory record ends the file (a truncated archive's
    stored members, e.g. torch's own zip inside ``model.zip``, can look like a zip to ``is_zipfile``)."""
    if not zipfile.is_zipfile(path):
        return False
    data = path.read_bytes()[-(65535 + 22) :]
    at = data.rfind(b"PK\x05\x06")
    return at >= 0 and at + 22 + int.from_bytes(data[at + 20 : at + 22], "little") == len(data)


def save_normalization(path: str | Path, vec_normalize) -> None:
    """Save a ``VecNormalize``'s observation statistics as plain arrays (no pickle)."""
    rms = vec_normalize.obs_rms
    np.savez(
        path,
        mean=np.asarray(rms.mean, dtype=np.float64),
        var=np.asarray(rms.var, dtype=np.float64),
        count=np.float64(rms.count),
        clip_obs=np.float64(vec_normalize.clip_obs),
        epsilon=np.float64(vec_normalize.epsilon),
        norm_obs=np.bool_(vec_normalize.norm_obs),
    )


class _Normalization:
    """``VecNormalize``'s observation transform, frozen: ``clip((x - mean) / sqrt(var + eps))``."""

    KEYS = ("mean", "var", "count", "clip_obs", "epsilon", "norm_obs")

    def __init__(self, path: Path, n_features: int) -> None:
        if not zipfile.is_zipfile(path):
            raise ModelFileError(f"{path}: not an .npz archive (truncated or another format)")
        try:
            with np.load(path, allow_pickle=False) as d:
                missing = set(self.KEYS) - set(d.files)
                if missing:
                    raise ModelFileError(f"{path}: normalisation statistics lack {sorted(missing)}")
                self.mean = np.asarray(d["mean"], dtype=np.float64)
                self.std = np.sqrt(np.asarray(d["var"], dtype=np.float64) + float(d["epsilon"]))
                self.clip = float(d["clip_obs"])
                self.enabled = bool(d["norm_obs"])
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            if isinstance(exc, ModelFileError):
                raise
            raise ModelFileError(f"{path}: damaged normalisation statistics ({type(exc).__name__}: {exc})") from None
        if self.mean.shape != (n_features,):
            raise ModelFileError(
                f"{path}: normalisation statistics have shape {self.mean.shape}, the features have ({n_features},)"
            )
        if not (
            np.all(np.isfinite(self.mean)) and np.all(np.isfinite(self.std)) and np.all(self.std > 0) and self.clip > 0
        ):
            raise ModelFileError(f"{path}: normalisation statistics are not finite and positive")

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if not self.enabled:
            return x
        return np.clip((x - self.mean) / self.std, -self.clip, self.clip).astype(np.float32)


def model_directory(model_path: str | Path | None, what: str = "model_path") -> tuple[Path, dict[str, Any]]:
    """``(directory, checked metadata)`` of a model written by ``gear-train``, given as its directory
    or its ``model.zip`` (None: the shipped model); a ``ModelFileError`` naming ``what`` otherwise."""
    path = DEFAULT_MODEL if model_path is None else Path(model_path)
    if path.is_file() and path.suffix == ".zip":
        path = path.parent
    zip_file, meta_file = path / "model.zip", path / "metadata.json"
    if not zip_file.is_file():
        also = "" if meta_file.is_file() else " and no metadata.json"
        raise ModelFileError(
            f"{what} {str(model_path)!r}: {zip_file}: the model file does not exist "
            f"(no model.zip{also}: give a model directory written by gear-train)"
        )
    return path, read_metadata(meta_file)


def ars_model_files(model_dir: Path, what: str = "--model") -> tuple[Path, dict[str, Any]]:
    """``(model.zip, checked metadata)`` of an ARS model directory written by ``gear-train``, for tools that edit
    its weights; a :class:`ModelFileError` naming ``what`` otherwise."""
    meta_file, zip_file = model_dir / "metadata.json", model_dir / "model.zip"
    if not meta_file.is_file() or not zip_file.is_file():
        raise ModelFileError(f"{what} {model_dir}: no metadata.json and model.zip there (a gear-train model directory)")
    meta = read_metadata(meta_file)
    if meta["algorithm"] != "ars":
        raise ModelFileError(f"{what} {model_dir}: algorithm {meta['algorithm']!r}, this needs an ars model")
    return zip_file, meta


def read_metadata(meta_file: Path) -> dict[str, Any]:
    """The checked ``metadata.json`` of a model directory (:class:`ModelFileError` naming the problem)."""
    if not meta_file.is_file():
        raise ModelFileError(
            f"{meta_file.parent} has no metadata.json: it is not a model directory written by gear-train"
        )
    try:
        meta = json.loads(meta_file.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{meta_file}: not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ModelFileError(f"{meta_file}: expected a JSON object, got {type(meta).__name__}")
    for key in ("algorithm", "sensors", "actuators", "features"):
        if key not in meta:
            raise ModelFileError(f"{meta_file} lacks the entry {key!r}")
    if meta["algorithm"] not in ALGORITHMS:
        raise ModelFileError(f"{meta_file}: algorithm = {meta['algorithm']!r} is not one of {list(ALGORITHMS)}")
    for key in ("sensors", "actuators"):
        v = meta[key]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            raise ModelFileError(f"{meta_file}: {key} = {v!r} is invalid: expected a non-empty list of names")
    if not isinstance(meta["features"], dict):
        raise ModelFileError(f"{meta_file}: features must be a mapping, got {type(meta['features']).__name__}")
    try:
        FeatureConfig.from_dict(meta["features"])
    except (ValueError, TypeError) as exc:
        raise ModelFileError(f"{meta_file}: features: {exc}") from None
    if not isinstance(meta.get("env", {}), dict):
        raise ModelFileError(f"{meta_file}: env must be a mapping")
    return meta


class RLController(Controller):
    """Deploy a model trained by ``gear-train`` through the common predict protocol.

    Parameters
    ----------
    env : gym.Env or None
        The env the controller will act on (any wrapping; ``unwrapped`` must be a
        ``GearVibrationEnv``). Its sensors and actuators must be the ones the model was
        trained with. ``None`` skips the check.
    model_path : str, Path or None
        A model directory written by ``gear-train`` (or the ``model.zip`` inside one);
        ``None`` = the shipped model. Loading executes pickled code: trusted files only.
    deterministic : bool
        Default for ``predict`` (the mean action of SAC/PPO, TD3's actor output).
    device : str
        Torch device (``"cpu"``).
    fast_eval : bool
        Deterministic actions from :class:`controllers.rl.fast_policy.FastActor` (the actor MLP in
        numpy, >= 10x faster than SB3's ``predict``, equal to float32 round-off, not bit for bit)
        when it can represent the model; False (default): SB3's ``predict``, bit-identical to
        the published results.

    The policy learned forces in newtons: when the env's ``force_limit`` differs from the
    training env's (``metadata["env"]["force_limit"]``) the action is rescaled by their ratio
    so that the same forces act (still clipped at the env's limit).
    """

    name = "rl"

    def __init__(
        self,
        env=None,
        model_path: str | Path | None = None,
        deterministic: bool = True,
        device: str = "cpu",
        fast_eval: bool = False,
    ) -> None:
        path, self.metadata = model_directory(model_path)
        self.algorithm = self.metadata["algorithm"]
        self.sensors = tuple(self.metadata["sensors"])
        self.actuators = tuple(self.metadata["actuators"])
        self.feature_config = FeatureConfig.from_dict(self.metadata["features"])
        super().__init__(len(self.actuators))
        trained_env = self.metadata.get("env", {})
        self.trained_force_limit = trained_env.get("force_limit")
        self.force_ratio = 1.0
        self.path = path
        if env is not None:
            self._check_env(env)
            if self.trained_force_limit is not None:
                # the policy learned forces in newtons: keep them when the env's actuator limit differs
                self.force_ratio = float(self.trained_force_limit) / float(env.unwrapped.force_limit)
        self.model = load_sb3_model(self.algorithm, path / "model.zip", device=device)
        self.features = FeatureBuilder(self.feature_config, len(self.sensors), len(self.actuators), self.sensors)
        expected = self.model.observation_space.shape
        if expected != (self.features.n_features,):
            raise ValueError(
                f"{path}: the model expects observations of shape {expected}, the stored "
                f"feature configuration gives ({self.features.n_features},)"
            )
        norm_file = path / "vecnormalize.npz"
        self.normalization = _Normalization(norm_file, self.features.n_features) if norm_file.is_file() else None
        self.deterministic = bool(deterministic)
        self.trained_frequencies = tuple(self.metadata.get("frequencies", ()))
        self._last_action = np.zeros(self.n_actions)
        self._fresh = True
        self.fast_actor = FastActor.from_model(self.model) if fast_eval else None
        self.velocity_base: VelocityBase | None = None
        self.speed: float | None = None
        self.speed_env = None  # the env whose tachometer is read every sample (a scheduled speed), else None
        if env is not None:  # else bound by prepare(env)
            self._bind(env)

    def _check_env(self, env) -> None:
        """Refuse an env whose sensors, actuators, references or sampling differ from the model's
        (a ``ValueError`` naming both)."""
        base = env.unwrapped
        trained_env = self.metadata.get("env", {})
        if tuple(base.sensors) != self.sensors or tuple(base.actuators) != self.actuators:
            raise ValueError(
                f"the model {self.path} was trained with sensors {list(self.sensors)} and actuators "
                f"{list(self.actuators)}; the env has {list(base.sensors)} and {list(base.actuators)}"
            )
        if getattr(base, "harmonics", 0) < 1:
            raise ValueError("the env must have harmonics >= 1: the policy reads the mesh phase")
        spm = trained_env.get("samples_per_mesh")
        if spm is not None and int(base.system.samples_per_mesh) != int(spm):
            raise ValueError(
                f"the model was trained with samples_per_mesh = {spm}; the env has "
                f"{base.system.samples_per_mesh} (its error history would mean other delays)"
            )

    def _bind(self, env) -> None:
        """The velocity-feedback base (residual policies) and the tachometer of ``env``.

        When ``env``'s speed is scheduled (a run-up) the tachometer is read every sample
        (:func:`controllers.scheduled.current_speed`): the speed feature (unless the env observes
        the speed) and the base's gain and sample time (the last sample's) follow it. At a
        constant speed they are the start values (bit for bit the earlier actions).
        """
        if self.feature_config.residual:
            self.velocity_base = VelocityBase(env, self.feature_config)
        self.speed = tachometer(env)
        self.speed_env = env.unwrapped if speed_changes(env) else None

    def _prepare(self, env, seed: int | None) -> dict[str, Any]:
        """Bind to the episode's ``env`` (speed, sample time), checked against the model (:meth:`_check_env`)."""
        self._check_env(env)
        self._bind(env)
        return {}

    def _reset(self) -> None:
        super()._reset()
        self._fresh = True
        self._last_action[:] = 0.0

    def _lane_shared(self) -> tuple[Any, ...]:
        """The lanes share the model and its data; each has its own feature history."""
        shared = (self.model, self.normalization, self.metadata, self.feature_config, self.speed_env)
        return (*super()._lane_shared(), *shared)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool | None = None,
    ) -> tuple[np.ndarray, Any]:
        det = self.deterministic if deterministic is None else bool(deterministic)
        return super().predict(observation, state, episode_start, det)

    def policy_features(self, observation: np.ndarray) -> np.ndarray:
        """Advance the observation pipeline by one raw observation; returns the model's input."""
        speed = self._read_tachometer()
        if self._fresh:
            x = self.features.reset(observation, self.speed if speed is None else speed)
            self._fresh = False
        else:
            x = self.features.step(observation, self._last_action, speed)
        return self.normalization(x) if self.normalization is not None else x

    def _read_tachometer(self) -> float | None:
        """The scheduled speed now (None at a constant speed, or when the env observes it); sets the base's
        gain and sample time (:meth:`_bind`)."""
        env = self.speed_env
        if env is None:
            return None
        speed = current_speed(env)
        if self.velocity_base is not None:
            self.velocity_base.set_speed(speed, float(env.plant.timing[TIME_SAMPLE]))
        return None if self.speed is None else speed

    def _predict(self, observation: np.ndarray) -> np.ndarray:
        x = self.policy_features(observation)
        det = getattr(self, "_deterministic_now", self.deterministic)
        a = self.policy_action(x, det)
        a = np.clip(np.asarray(a, dtype=np.float64).reshape(-1), -1.0, 1.0)
        self._last_action[:] = a
        if self.velocity_base is None:
            if self.feature_config.residual:
                raise RuntimeError(f"{self.path}: a residual policy needs its env: pass env= or call prepare(env)")
            return (self.feature_config.action_scale * self.force_ratio) * a
        b = self.velocity_base(self.features.sensors)  # the base's forces in newtons: the env's limit
        return self.force_ratio * env_action(self.feature_config, a, b / self.force_ratio)

    # -- features -> policy action: SB3's predict, or the fast numpy actor (fast_eval) -------------
    def policy_action(self, features: np.ndarray, deterministic: bool) -> np.ndarray:
        """The policy's action for the model input ``features`` (before clipping and scaling)."""
        if deterministic and self.fast_actor is not None:
            return self.fast_actor(features)
        a, _ = self.model.predict(features, deterministic=deterministic)
        return a
