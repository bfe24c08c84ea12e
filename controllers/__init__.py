"""Controllers for GearVibration-v0: adaptive filters and the RL baseline, one predict protocol."""

from . import fxlms
from .adaptive import KernelController, NoControl, VelocityFeedback, mesh_orders
from .base import Controller
from .evaluation import EpisodeRecord, run_episode
from .fxlms import AdaptiveFilterController, FxLMS, FxLMSNotch, NotchFxLMS, VSMFxLMS, VSMFxLMSVelocityFeedback  # noqa: F401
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
    "VelocityFeedback",
    "NoControl",
    "SecondaryPath",
    "identify_secondary_path",
    "mesh_orders",
    *fxlms.__all__,
]
