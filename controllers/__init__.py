"""Controllers for GearVibration-v0: adaptive filters and the RL baseline, one predict protocol."""

from .adaptive import KernelController, NoControl, VelocityFeedback, mesh_orders
from .base import Controller
from .evaluation import EpisodeRecord, run_episode
from .fxlms import AdaptiveFilterController, FxLMS, FxLMSNotch, NotchFxLMS, VSMFxLMS, VSMFxLMSVelocityFeedback
from .registry import available, make, register
from .secondary_path import SecondaryPath, identify_secondary_path

for _cls in (NoControl, VelocityFeedback, FxLMS, NotchFxLMS, FxLMSNotch, VSMFxLMS, VSMFxLMSVelocityFeedback):
    register(_cls.name, _cls)
del _cls

__all__ = [
    "Controller",
    "make",
    "register",
    "available",
    "run_episode",
    "EpisodeRecord",
    "KernelController",
    "AdaptiveFilterController",
    "FxLMS",
    "NotchFxLMS",
    "FxLMSNotch",
    "VSMFxLMS",
    "VSMFxLMSVelocityFeedback",
    "VelocityFeedback",
    "NoControl",
    "SecondaryPath",
    "identify_secondary_path",
    "mesh_orders",
]
