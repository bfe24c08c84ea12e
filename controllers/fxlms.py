r"""The paper's filter controllers as policies: FxLMS, notch FxLMS, the combined structure, VSMFxLMS.

All of them are one class, :class:`AdaptiveFilterController` (a
:class:`~controllers.adaptive.KernelController`), configured differently: the equations, sign
convention and stability bounds are in :mod:`controllers.kernel`; what each accepts is in
:mod:`controllers.settings`.

=================  ==========================================================================
``fxlms``          broadband FxLMS (Eq. 10, 12), fixed step, reference ``"imc"``
``notch-fxlms``    multi-band notch FxLMS on mesh orders (Eqs. 9, 13), fixed step
``fxlms+notch``    the paper's parallel structure (Fig. 3), fixed steps
``vsmfxlms``       the combined structure with the block-weighted versiera step (Eq. 15)
                   and momentum (Eq. 22) on both weight sets: the paper's algorithm
``vsmfxlms+        VSMFxLMS with online modelling of its whole path (auxiliary noise: the FIR
online``           and the notch's harmonic matrix, :mod:`controllers.online_modelling`)
``vsmfxlms+vfb``   VSMFxLMS around an inner collocated velocity feedback (a hybrid, not the
                   paper's algorithm; its secondary path is identified with the feedback on;
                   inner gain by the rule ``velocity_gain="auto"``, :mod:`controllers.gain_rule`)
``vsmfxlms-        VSMFxLMS whose path model follows the speed (``schedule_path``,
tracking``         :mod:`controllers.path_tracking`) with steps normalised so that one setting
                   serves the speed range; ``vsmfxlms+vfb-tracking`` the same around velocity
                   feedback; ``fxlms-tracking`` the same for broadband FxLMS
=================  ==========================================================================

The class defaults (``_defaults``) are the bare settings (``preset=None``): each class names its
structure and the values where it departs from the settings dataclasses' defaults
(:mod:`controllers.settings`, the one source of defaults). The fixed-step filters use the paper's
larger step ``mu = 1e-3``; for VSMFxLMS the paper leaves ``alpha``, ``L`` and the momentum open,
and these are choices (``eta = 0.5``, ``beta = 2e-3``; ``alpha = 1`` and ``L = 20`` are
:class:`~controllers.settings.StepRuleSettings`' defaults).
The tuned settings per operating point are the presets (:mod:`controllers.presets`), the default
of ``controllers.make(name, env=env)``; ``preset="paper"`` gives the paper's literal steps.
"""

from __future__ import annotations

from typing import Any

from .adaptive import KernelController
from .settings import ControllerSettings

__all__ = [
    "AdaptiveFilterController",
    "FxLMS",
    "NotchFxLMS",
    "FxLMSNotch",
    "VSMFxLMS",
    "VSMFxLMSVelocityFeedback",
    "VSMFxLMSTracking",
    "VSMFxLMSVelocityFeedbackTracking",
    "FxLMSTracking",
    "VSMFxLMSOnline",
]


class AdaptiveFilterController(KernelController):
    """The one adaptive filter: broadband and/or notch FxLMS, step-size rule, momentum.

    Subclasses differ only by ``_defaults`` (flat keyword defaults, dropped where they do not
    apply); the keywords are those of :class:`controllers.settings.ControllerSettings`.
    """

    name = "adaptive"

    def __init__(self, env=None, settings: ControllerSettings | None = None, **kwargs: Any) -> None:
        super().__init__(env, settings, **kwargs)

    @classmethod
    def from_preset(cls, preset: dict[str, Any], /, env=None, **kwargs: Any) -> AdaptiveFilterController:
        """Build with a preset's keys layered over the class defaults, under ``kwargs``.

        The preset acts as more class defaults (``ControllerSettings.from_flat``): a keyword
        overrides a preset key, a preset key that no longer applies is dropped, a keyword
        that does not apply raises (``controllers.make(name, env=env, preset=...)``).
        """
        return cls(env, ControllerSettings.from_flat({**cls._defaults, **preset}, **kwargs))


class FxLMS(AdaptiveFilterController):
    """Broadband FxLMS (Eq. 12) on the internal-model reference, fixed step."""

    name = "fxlms"
    _defaults = {"broadband": True, "notch": False, "step_rule": "fixed", "step_size": 1e-3}


class NotchFxLMS(AdaptiveFilterController):
    """Multi-band notch FxLMS (Eq. 13) on mesh orders (harmonics and sub-harmonics), fixed step."""

    name = "notch-fxlms"
    _defaults = {"broadband": False, "notch": True, "step_rule": "fixed", "step_size": 1e-3}


class FxLMSNotch(AdaptiveFilterController):
    """The paper's parallel structure (Fig. 3): notch + broadband FxLMS, fixed steps."""

    name = "fxlms+notch"
    _defaults = {"broadband": True, "notch": True, "step_rule": "fixed", "step_size": 1e-3}


class VSMFxLMS(AdaptiveFilterController):
    """The paper's VSMFxLMS: combined structure, block-weighted versiera step (Eq. 15), momentum (Eq. 22)."""

    name = "vsmfxlms"
    _defaults = {
        "broadband": True,
        "notch": True,
        "step_rule": "versiera",
        "beta": 2e-3,
        "momentum": 0.5,
    }


class VSMFxLMSOnline(AdaptiveFilterController):
    """VSMFxLMS with online modelling of its whole path: the FIR and the notch's harmonic matrix.

    Auxiliary white noise on the actuators (:mod:`controllers.online_modelling`); its presets are the
    rig's ``vsmfxlms`` settings with the noise RMS and modelling step of the rig (:mod:`controllers.presets`).
    """

    name = "vsmfxlms+online"
    _defaults = dict(VSMFxLMS._defaults, online_modelling=True)


class VSMFxLMSVelocityFeedback(AdaptiveFilterController):
    r"""Hybrid: VSMFxLMS around an inner collocated velocity feedback (not the paper's algorithm).

    The inner loop ``F_j = -g_j (y_j(n) - y_j(n-1)) / T`` changes the plant the filter sees (at
    1.05 it holds the self-excited torus that defeats every pure filter, docs/quasi_periodic.md);
    the filter's secondary path is identified with it on. Its gain is, by default,
    ``velocity_gain="auto"`` (:mod:`controllers.gain_rule`, docs/gain_rule.md): each collocated
    loop at the gain margin ``GM = velocity_gain_margin`` (default 8) below the stability limit
    of the sampled mass line,

    .. math::  g_j = \frac{a_{max}(d, s)\, T}{h_{1,j}\, \mathrm{GM}}, \qquad a_{max}(0, 0) = 1,

    with ``h_1,j`` the measured collocated displacement one sample after a 1 N force held for
    one sample (an impulse test on the identification's copy of the env) and ``d`` the
    actuator delay: ``T / h_1 = 2 m / T`` is where ``z^2 + (a - 1) z + a``, the loop's
    characteristic polynomial, leaves the unit circle. Why a margin of 8: the inner loop must be
    strong enough to hold the torus at 1.05 (GM <= 10) and weak enough to keep the transmission
    error at 0.52 (GM >= 7.4) and 2.49 stable (GM >= 5). A number (N s/m, one or per actuator)
    replaces the rule.
    """

    name = "vsmfxlms+vfb"
    _defaults = dict(VSMFxLMS._defaults, velocity_gain="auto")


class VSMFxLMSTracking(AdaptiveFilterController):
    r"""VSMFxLMS that follows the speed: the path over speed (``schedule_path``) and normalised steps.

    One setting for every speed, no preset per frequency. The broadband set is NLMS: its versiera step
    over ``eps + sum r^2`` (the power of its filtered references, which moves with the path gain);
    the notch set is matrix-normalised: the Newton step ``P = (C^T C / 2 + (rho + eps) I)^-1`` with
    ``C`` the harmonic matrix at the tachometer speed (:mod:`controllers.kernel.path_schedule`), so
    every direction of its weights converges at ``2 mu`` whatever the path's gain at that speed.
    Mesh orders 1-4 on the internal-model reference, effort weight 0.014 and the FIR cap of 128 taps
    are the ``"standard"`` preset's at 0.52; the bounds ``beta = 1e-5`` (broadband) and
    ``notch_beta = 1e-4`` are the best of a small grid on the paper rig's run-up (seed 0).
    """

    name = "vsmfxlms-tracking"
    _defaults = {
        **VSMFxLMS._defaults,
        "harmonics": 4,
        "subharmonic_denominator": 1,
        "reference": "imc",
        "beta": 1e-5,
        "notch_beta": 1e-4,
        "momentum": 0.3,
        "normalised": True,
        "notch_normalised": "matrix",
        "notch_effort": 0.014,
        "identification": {"max_length": 128},
        "schedule_path": True,
    }


class VSMFxLMSVelocityFeedbackTracking(AdaptiveFilterController):
    """``vsmfxlms-tracking`` around an inner collocated velocity feedback of 6e4 N s/m (a hybrid).

    The path over speed is identified with the feedback on at every grid speed. The feedback holds
    the gear off the high branch of the jump near ``Omega = 0.53-0.6``, which no filter prevents
    (a filter's force there knocks the gear onto it); 6e4 N s/m is the best of 3e4, 6e4, 1e5 and the
    gain rule on the paper rig's run-up (seed 0).
    """

    name = "vsmfxlms+vfb-tracking"
    _defaults = {**VSMFxLMSTracking._defaults, "velocity_gain": 6e4}


class FxLMSTracking(AdaptiveFilterController):
    """Broadband FxLMS (NLMS, internal-model reference) whose path model follows the speed (``schedule_path``)."""

    name = "fxlms-tracking"
    _defaults = {
        **FxLMS._defaults,
        "reference": "imc",
        "step_size": 0.01,
        "normalised": True,
        "identification": {"max_length": 128},
        "schedule_path": True,
    }
