"""Test helper: a controller run through the predict protocol, as a user's loop runs it."""

from __future__ import annotations

import numpy as np


def predict_actions(ctrl, env, seed: int, n: int) -> np.ndarray:
    """``(n, J)`` actions of ``ctrl.predict`` on ``env`` from ``reset(seed)`` (the controller reset too)."""
    obs, _ = env.reset(seed=seed)
    ctrl.reset()
    out = []
    for _ in range(n):
        a, _ = ctrl.predict(obs)
        out.append(a)
        obs, *_ = env.step(a)
    return np.array(out)
