"""Controllers for GearVibration-v0: adaptive filters and the RL baseline, one predict protocol."""

from functools import partial

from . import fxlms
from .adaptive import KernelController, NoControl, VelocityFeedback, mesh_orders
from .base import Controller
from .evaluation import EpisodeRecord, run_episode
from .fxlms import (  # noqa: F401
    AdaptiveFilterController,
    FxLMS,
    FxLMSNotch,
    FxLMSTracking,
    NotchFxLMS,
    VSMFxLMS,
    VSMFxLMSOnline,
    VSMFxLMSTracking,
    VSMFxLMSVelocityFeedback,
    VSMFxLMSVelocityFeedbackTracking,
)
from .registry import available, make, register
from .scheduled import SpeedScheduled
from .secondary_path import SecondaryPath, identify_secondary_path

for _cls in (
    NoControl,
    VelocityFeedback,
    FxLMS,
    NotchFxLMS,
    FxLMSNotch,
    VSMFxLMS,
    VSMFxLMSVelocityFeedback,
    VSMFxLMSTracking,
    VSMFxLMSVelocityFeedbackTracking,
    FxLMSTracking,
    VSMFxLMSOnline,
):
    register(_cls.name, _cls)
del _cls
register("vsmfxlms-scheduled", partial(SpeedScheduled, controller="vsmfxlms"))  # gain scheduling by speed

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
    "SpeedScheduled",
    *fxlms.__all__,
]
