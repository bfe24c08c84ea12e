"""Warm start: an ARS run that starts from a trained model's linear policy (``init_model``).

``init_model: controllers/rl/models/ars_speed`` (a model directory written by ``gear-train``,
or its ``model.zip`` with ``metadata.json`` beside it) starts ``gear-train --algo ars`` from
that model's weights ``W`` instead of zero. Only the policy's weights are read
(``policy.pth``, not the pickled ``data``). The model must have been trained with ARS on the
same sensors and actuators and the same features, so that every column of ``W`` means the
same input; the differences allowed are more speed bands (``features.speed_bands`` a
superset of the model's, same width), a longer memory (``features.error_history`` /
``action_history`` at least the model's) and tracked lines (``features.line_orders``) on a model
without them: the new bands' reference columns, the new lags' columns and the lines' columns start
at zero (:func:`padded_weights`), which is the same policy, since a band's weight
does not depend on the other bands (:func:`controllers.rl.features.band_weights`) and a lag
with zero weight adds nothing. Anything else raises a ``ValueError`` naming the mismatch.

:func:`chain_record` gives ``metadata.json``'s ``init_model`` entry: the start model's path,
commands and training wall time, and the wall time of the whole chain.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from controllers.rl.features import FeatureConfig, band_columns, band_indices, line_columns

__all__ = ["init_model_files", "padded_weights", "warm_start", "chain_record"]

MEMORY = ("error_history", "action_history")  # feature options a warm start may lengthen (zero columns)
# the tracked lines, which a warm start may add to a model without them (zero columns)
LINES = ("line_orders", "line_periods", "line_sensors", "line_scale")


def init_model_files(init_model: str | Path) -> tuple[Path, dict[str, Any]]:
    """``(model.zip, checked metadata)`` of ``init_model`` (a model directory or its ``model.zip``)."""
    from controllers.rl.policy import MODELS_DIR, model_directory

    from .settings import packaged

    folder, meta = model_directory(packaged(Path(init_model), MODELS_DIR, (("rl", "models"),)), "init_model")
    zip_file = folder / "model.zip"
    if meta["algorithm"] != "ars":
        raise ValueError(
            f"init_model {str(init_model)!r} was trained with {meta['algorithm']!r}; a warm start needs ars"
        )
    return zip_file, meta


def _band_columns(old: FeatureConfig, new: FeatureConfig, where: str) -> list[int]:
    """Per old band, the index of the same band in ``new``'s (``ValueError`` if any other feature differs)."""
    a, b = old.to_dict(), new.to_dict()
    for key in a:
        if key in LINES and not old.line_orders:  # a model without tracked lines: this run may add them
            continue
        if key in MEMORY:
            if b[key] < a[key]:
                raise ValueError(
                    f"{where}: features.{key} = {b[key]!r} in this run, shorter than the model's {a[key]!r}"
                )
        elif key != "speed_bands" and a[key] != b[key]:
            raise ValueError(f"{where}: features.{key} = {a[key]!r} in the model, {b[key]!r} in this run")
    index = []
    for c in old.speed_bands:
        hits = band_indices(new.speed_bands, c)
        if len(hits) != 1:
            raise ValueError(
                f"{where}: features.speed_bands {list(new.speed_bands)} must hold each of the model's "
                f"{list(old.speed_bands)} once (got {len(hits)} for {c:g})"
            )
        index.append(hits[0])
    if not old.speed_bands and new.speed_bands:
        raise ValueError(f"{where}: the model has no speed bands; this run has {list(new.speed_bands)}")
    return index


def _n_lines(c: FeatureConfig, n_sensors: int) -> int:
    """The tracked lines' columns of ``c`` with ``n_sensors`` sensors (all bands)."""
    tracked = n_sensors if c.line_sensors is None else len(c.line_sensors)
    return 2 * tracked * c.line_orders * max(1, len(c.speed_bands)) if c.line_orders else 0


def padded_weights(
    w: np.ndarray, old: FeatureConfig, new: FeatureConfig, where: str = "init_model", n_sensors: int | None = None
) -> np.ndarray:
    """The model's weights ``w`` (actions, features of ``old``) laid out for the features of ``new``.

    The reference columns of a band that ``old`` lacks are zero, and so are the columns of the lags
    ``new`` adds to the error and action histories (the features' lag-major layout,
    :class:`controllers.rl.features.FeatureBuilder`); every other column is copied. ``n_sensors``
    (the sensors K of the error history) is needed when the error history grows from none; else it
    is read from ``w``'s width.
    """
    w = np.asarray(w)
    index = _band_columns(old, new, where)
    per_band = 2 * old.harmonics
    n_old = per_band * max(1, len(old.speed_bands))
    n_new = per_band * max(1, len(new.speed_bands))
    n_actions, speed = w.shape[0], int(old.speed)
    rest = w.shape[1] - n_old - speed - n_actions * old.action_history
    if n_sensors is None and old.line_orders:
        raise ValueError(f"{where}: give n_sensors for a model with tracked lines")
    if n_sensors is None:
        n_sensors = rest // old.error_history if old.error_history else 0
    if (new.error_history or new.line_orders) and not n_sensors:
        raise ValueError(f"{where}: give n_sensors to add an error history or tracked lines to a model without")
    k, j = n_sensors, n_actions
    if rest != k * old.error_history + _n_lines(old, k):
        raise ValueError(f"{where}: the model's weights have {w.shape[1]} columns, its features another number")
    width = n_new + k * new.error_history + j * new.action_history + _n_lines(new, k) + speed
    out = np.zeros((w.shape[0], width), dtype=w.dtype)
    for i, b in enumerate(index or [0]):
        out[:, band_columns(old.harmonics, b)] = w[:, band_columns(old.harmonics, i)]
    src, dst = n_old, n_new
    for size, old_lags, new_lags in (
        (k, old.error_history, new.error_history),
        (j, old.action_history, new.action_history),
    ):
        out[:, dst : dst + size * old_lags] = w[:, src : src + size * old_lags]
        src, dst = src + size * old_lags, dst + size * new_lags
    if old.line_orders:  # the same lines (checked): each old band's lines to its new band
        for i, b in enumerate(index or [0]):
            out[:, line_columns(new, k, j, b)] = w[:, line_columns(old, k, j, i)]
    if speed:
        out[:, -1] = w[:, -1]
    return out


def warm_start(model, init_model: str | Path, features: dict[str, Any], sensors, actuators) -> None:
    """Set the ARS ``model``'s policy (and its search point ``model.weights``) to ``init_model``'s.

    ``features``: this run's feature options; ``sensors`` / ``actuators``: its env's names.
    """
    import torch as th
    from stable_baselines3.common.save_util import load_from_zip_file

    zip_file, meta = init_model_files(init_model)
    where = f"init_model {str(init_model)!r}"
    for key, now in (("sensors", list(sensors)), ("actuators", list(actuators))):
        if meta[key] != now:
            raise ValueError(f"{where}: {key} {meta[key]} in the model, {now} in this run")
    _, params, _ = load_from_zip_file(str(zip_file), load_data=False, device="cpu")
    saved = (params or {}).get("policy", {})
    target = model.policy.state_dict()
    if set(saved) != set(target):
        raise ValueError(f"{where}: policy parameters {sorted(saved)}, this run's policy has {sorted(target)}")
    old, new = FeatureConfig.from_dict(meta["features"]), FeatureConfig.from_dict(features)
    state = {}
    for name, tensor in saved.items():
        value = tensor.detach().cpu().numpy()
        if name.endswith("weight") and value.ndim == 2:
            value = padded_weights(value, old, new, where, n_sensors=len(sensors))
        if tuple(value.shape) != tuple(target[name].shape):
            raise ValueError(
                f"{where}: {name} has shape {tuple(value.shape)}, this run's policy {tuple(target[name].shape)}"
            )
        state[name] = th.as_tensor(value, dtype=target[name].dtype)
    model.policy.load_state_dict(state)
    model.weights = th.nn.utils.parameters_to_vector(model.policy.parameters()).detach().clone()


def chain_record(init_model: str | Path, train_wall_s: float) -> dict[str, Any]:
    """``metadata.json``'s ``init_model``: the start model's path, commands and wall times, and the chain's.

    ``train_wall_s``: this run's training wall time (s). The start model's own chain counts in full.
    """
    zip_file, meta = init_model_files(init_model)
    start = meta.get("init_model", {})
    before = float(start.get("chain_train_wall_s", meta.get("train_wall_s", 0.0)))
    return {
        "path": str(zip_file.parent),
        "commands": list(meta.get("commands", [])),
        "train_wall_s": meta.get("train_wall_s"),
        "time_budget_min": meta.get("time_budget_min"),
        "timesteps": meta.get("timesteps"),
        **({"init_model": start} if start else {}),
        "chain_train_wall_s": round(before + float(train_wall_s), 1),
    }
