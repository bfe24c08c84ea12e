"""The deterministic actor of a stable-baselines3 SAC or TD3 model (or an sb3-contrib ARS one), in numpy.

:meth:`FastActor.from_model` copies the actor MLP's weights once (float32, as torch holds
them); calling the :class:`FastActor` on a feature vector (or a batch of them) then gives what
``model.predict(features, deterministic=True)[0]`` gives, without torch: SAC's ``tanh`` of the
mean action, TD3's actor output, both mapped from ``[-1, 1]`` to the action space bounds as
SB3's ``unscale_action`` does; ARS's ``action_net`` output clipped to the bounds (its LinearPolicy
does not squash). The arithmetic is float32 like torch's, but the order of the
sums inside a matrix product is BLAS's, so the actions agree to float32 round-off (~1e-7),
not bit for bit. ``benchmarks/rl_fast_eval.py`` measures the speed against ``predict``.

Models this cannot represent (PPO, gSDE, a features extractor other than ``Flatten``, an
activation other than ReLU / Tanh / ELU / LeakyReLU) give ``None`` from ``from_model``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["FastActor"]

_ACTIVATIONS = {
    "ReLU": lambda h: np.maximum(h, np.float32(0.0)),
    "Tanh": np.tanh,
    "ELU": lambda h: np.where(h > 0, h, np.expm1(h)).astype(np.float32),
    "LeakyReLU": None,  # slope read from the module
}


def _layers(modules, torch) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[Any]] | None:
    """Weights and activations of a chain of ``Linear`` and activation modules (None if other)."""
    weights, acts = [], []
    for m in modules:
        name = type(m).__name__
        if isinstance(m, torch.nn.Linear):
            w = m.weight.detach().cpu().numpy().astype(np.float32)
            b = (
                m.bias.detach().cpu().numpy().astype(np.float32)
                if m.bias is not None
                else np.zeros(w.shape[0], np.float32)
            )
            weights.append((np.ascontiguousarray(w.T), b))
            acts.append(None)
        elif name in _ACTIVATIONS and weights and acts[-1] is None:
            if name == "LeakyReLU":
                slope = np.float32(m.negative_slope)
                acts[-1] = lambda h, s=slope: np.where(h >= 0, h, h * s).astype(np.float32)
            else:
                acts[-1] = _ACTIVATIONS[name]
        else:
            return None
    return weights, acts


class FastActor:
    """``features -> action`` of a deterministic actor MLP (module docstring)."""

    def __init__(
        self, layers, activations, squash: bool, low: np.ndarray, high: np.ndarray, clip: bool = False
    ) -> None:
        self.clip = bool(clip)  # clip to the bounds (no squash, no unscaling)
        self.layers = layers  # [(W^T (in, out) float32, bias (out,) float32)]
        self.activations = activations  # per layer: None or a function
        self.squash = bool(squash)
        self.low = np.asarray(low, dtype=np.float32)
        self.high = np.asarray(high, dtype=np.float32)
        self.n_features = layers[0][0].shape[0]

    @classmethod
    def from_model(cls, model) -> FastActor | None:
        """The fast actor of an SB3 SAC / TD3 ``model``, or None when it cannot represent it."""
        import torch
        from stable_baselines3.common.torch_layers import FlattenExtractor

        policy = model.policy
        actor = getattr(policy, "actor", None)
        kind = type(model).__name__
        if kind in ("ARS", "GearARS") and isinstance(policy.features_extractor, FlattenExtractor):
            chain = _layers(list(policy.action_net), torch)
            if chain is None or len(model.action_space.shape) != 1:
                return None
            clip = not policy.squash_output
            return cls(*chain, False, model.action_space.low, model.action_space.high, clip=clip)  # Tanh in chain
        if actor is None or not isinstance(actor.features_extractor, FlattenExtractor):
            return None
        if kind == "SAC" and not getattr(actor, "use_sde", False):
            chain = _layers(list(actor.latent_pi) + [actor.mu], torch)
            squash = True  # SAC's deterministic action: tanh(mean)
        elif kind == "TD3":
            chain = _layers(list(actor.mu), torch)  # ends with its Tanh
            squash = False
        else:
            return None
        if chain is None or len(model.action_space.shape) != 1:
            return None
        low, high = model.action_space.low, model.action_space.high
        return cls(chain[0], chain[1], squash, low, high)

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """Actions (float32) of features of shape ``(n_features,)`` or ``(n, n_features)``."""
        h = np.asarray(features, dtype=np.float32)
        for (w, b), act in zip(self.layers, self.activations, strict=True):
            h = h @ w + b
            if act is not None:
                h = act(h)
        if self.clip:
            return np.clip(h, self.low, self.high)
        if self.squash:
            h = np.tanh(h)
        return self.low + (np.float32(0.5) * (h + np.float32(1.0)) * (self.high - self.low))
