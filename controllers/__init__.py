"""Controllers for GearVibration-v0: adaptive filters and the RL baseline, one predict protocol."""

from .base import Controller
from .evaluation import EpisodeRecord, run_episode
from .registry import available, make, register

__all__ = ["Controller", "make", "register", "available", "run_episode", "EpisodeRecord"]
