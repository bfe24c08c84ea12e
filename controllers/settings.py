"""Configuration of the filter controllers: small dataclasses that say what they accept.

A :class:`ControllerSettings` holds the structure (which parts act) and one dataclass per
part: :class:`BroadbandSettings` (Eqs. 10-12), :class:`NotchSettings` (Eqs. 9, 13),
:class:`StepRuleSettings` (fixed or versiera step, Eqs. 14-15, momentum Eq. 22, leakage,
normalisation), :class:`FeedbackSettings` (inner collocated feedback),
:class:`ModellingSettings` (online secondary-path modelling) and
:class:`IdentificationSettings` (the secondary path, identified or given). A part that does
not act is ``None``. ``error_sensors`` names the sensors the filters adapt on (default: every
sensor but ``"te"``); the inner feedback reads the displacement sensor named as its actuator
whether or not it is an error sensor, so the filters can adapt on housing accelerometers while
the feedback reads the shaft probes.

``controllers.make(name, env=env, **kw)`` and the presets use flat keywords (``step_size``,
``notch_beta``, ...): :meth:`ControllerSettings.from_flat` maps each onto its field
(:data:`FLAT_KEYS`) and raises ``ValueError`` for a keyword that does not apply to the chosen
controller, saying why (``step_size`` under ``step_rule='versiera'``, ``alpha``/``beta``
under the fixed rule, ``notch_*`` without a notch, ``filter_length`` without broadband,
``modelling_*`` without ``online_modelling``).

>>> s = ControllerSettings.from_flat(broadband=True, step_size=1e-3)
>>> s.broadband.filter_length, s.step.step_size, s.notch is None
(16, 0.001, True)
>>> ControllerSettings.from_flat(broadband=True, step_rule="versiera", step_size=1e-3)
Traceback (most recent call last):
...
ValueError: step_size = 0.001 does not apply: under step_rule='versiera' the step is beta (1 - 1 / ...
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gear_env.config import check_integer

from .checks import _flag, check_number
from .path_settings import IdentificationSettings, ModellingSettings

__all__ = [
    "mesh_orders",
    "BroadbandSettings",
    "NotchSettings",
    "StepRuleSettings",
    "FeedbackSettings",
    "ModellingSettings",
    "IdentificationSettings",
    "ControllerSettings",
    "FLAT_KEYS",
    "flat_keys",
    "check_number",
    "check_integer",
]


DEFAULT_GAIN_MARGIN = 8.0  # velocity_gain="auto": 18 dB below the sampled mass-line limit (controllers.gain_rule)


@dataclass(frozen=True)
class BroadbandSettings:
    """Broadband FxLMS: ``filter_length`` taps on reference ``"imc"`` (internal model), ``"sensor"`` or ``"te"``."""

    filter_length: int = 16
    reference: str = "imc"

    def __post_init__(self) -> None:
        object.__setattr__(self, "filter_length", check_integer("filter_length", self.filter_length, 1, 4096))
        if self.reference not in ("imc", "sensor", "te"):
            raise ValueError(f"reference = {self.reference!r} is invalid: choose 'imc', 'sensor' or 'te'")


@dataclass(frozen=True)
class NotchSettings:
    """Notch FxLMS on mesh orders ``m / M`` (``harmonics`` H, ``subharmonic_denominator`` M) or ``orders``.

    ``normalisation``: None (as the step rule's ``normalised``), False, True / ``"order"``
    (per-order NLMS) or ``"matrix"`` (Newton-like); ``effort`` rho; ``harmonic_model``:
    ``"measured"`` harmonic transfer matrix or the LTI ``"fir"`` fallback; ``slew_limit``
    (``notch_slew_limit``, N/s or ``"actuator"``): the notch weights scaled onto the amplifier's slew
    rate at the tachometer speed (needs ``schedule_path``).
    """

    harmonics: int = 5
    subharmonic_denominator: int = 4
    orders: tuple[float, ...] | None = None
    normalisation: bool | str | None = dataclasses.field(default=None, metadata={"flat": "notch_normalised"})
    effort: float = dataclasses.field(default=0.0, metadata={"flat": "notch_effort"})
    harmonic_model: str = "measured"
    harmonic_tolerance: float = 0.0
    # the notch output's slew bound (N/s; "actuator": the env's actuator_slew_rate; None: off), read at the
    # tachometer speed of the path over speed (controllers.kernel.path_schedule.limit_notch_slew)
    slew_limit: float | str | None = dataclasses.field(default=None, metadata={"flat": "notch_slew_limit"})

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "harmonics", check_integer("harmonics", self.harmonics, 1, 64))
        s(
            self,
            "subharmonic_denominator",
            check_integer("subharmonic_denominator", self.subharmonic_denominator, 1, 64),
        )
        if self.orders is not None:
            o = np.asarray(self.orders, dtype=np.float64).reshape(-1)
            if o.size == 0 or not np.all(np.isfinite(o)) or np.any(o <= 0):
                raise ValueError(f"orders = {self.orders!r} is invalid: give positive mesh orders")
            s(self, "orders", tuple(float(v) for v in o))
        if self.normalisation not in (None, True, False, "order", "matrix"):
            raise ValueError(
                f"notch_normalised = {self.normalisation!r} is invalid: choose False, True / 'order' "
                "(per-order NLMS) or 'matrix' (Newton-like, P = (C^T C / 2 + eps I)^-1)"
            )
        s(self, "effort", check_number("notch_effort", self.effort, 0.0, 1e12))
        if self.harmonic_model not in ("measured", "fir"):
            raise ValueError(f"harmonic_model = {self.harmonic_model!r} is invalid: choose 'measured' or 'fir'")
        s(
            self,
            "harmonic_tolerance",
            check_number("harmonic_tolerance", self.harmonic_tolerance, 0.0, 1.0, hi_open=True),
        )
        if isinstance(self.slew_limit, str):
            if self.slew_limit != "actuator":
                raise ValueError(
                    f"notch_slew_limit = {self.slew_limit!r} is invalid: give a slew rate in N/s, 'actuator' "
                    "(the env's actuator_slew_rate) or None"
                )
        elif self.slew_limit is not None:
            s(self, "slew_limit", check_number("notch_slew_limit", self.slew_limit, 0.0, 1e15, lo_open=True))


@dataclass(frozen=True)
class StepRuleSettings:
    """Step rule of the weight sets: ``"fixed"`` (``step_size``) or ``"versiera"`` (``alpha``, ``beta``, Eq. 15).

    ``notch_*`` values default to the broadband ones; ``momentum`` eta (Eq. 22), ``leakage``
    lambda, ``normalised`` (NLMS), ``regularisation`` eps, ``max_weight`` (divergence guard),
    ``anti_windup`` kappa in [0, 1]: the share of the filters' clipped excess taken out of their
    weights per clipped sample (back-calculation, :func:`controllers.kernel.rules.anti_windup_update`;
    0 is off, the old behaviour: the weights integrate the clipped part and wind up).
    """

    rule: str = dataclasses.field(default="fixed", metadata={"flat": "step_rule"})
    step_size: float = 0.0
    notch_step_size: float | None = None
    alpha: float = 1.0
    beta: float = 0.0
    notch_beta: float | None = None
    block_length: int = 20
    momentum: float = 0.0
    notch_momentum: float | None = None
    normalised: bool = False
    leakage: float = 0.0
    regularisation: float = 1e-6
    max_weight: float = 1e9
    anti_windup: float = 0.0

    def __post_init__(self) -> None:
        s = object.__setattr__
        if self.rule not in ("fixed", "versiera"):
            raise ValueError(f"step_rule = {self.rule!r} is invalid: choose 'fixed' or 'versiera' (Eq. 14/15)")
        s(self, "step_size", check_number("step_size", self.step_size, 0.0, 1e6))
        s(
            self,
            "notch_step_size",
            self.step_size
            if self.notch_step_size is None
            else check_number("notch_step_size", self.notch_step_size, 0.0, 1e6),
        )
        s(self, "alpha", check_number("alpha", self.alpha, 0.0, 1e12))
        s(self, "beta", check_number("beta", self.beta, 0.0, 1e6))
        s(
            self,
            "notch_beta",
            self.beta if self.notch_beta is None else check_number("notch_beta", self.notch_beta, 0.0, 1e6),
        )
        s(self, "block_length", check_integer("block_length", self.block_length, 1, 100000))
        s(self, "momentum", check_number("momentum", self.momentum, 0.0, 1.0, hi_open=True))
        s(
            self,
            "notch_momentum",
            self.momentum
            if self.notch_momentum is None
            else check_number("notch_momentum", self.notch_momentum, 0.0, 1.0, hi_open=True),
        )
        s(self, "normalised", bool(self.normalised))
        s(self, "leakage", check_number("leakage", self.leakage, 0.0, 1.0, hi_open=True))
        s(self, "regularisation", check_number("regularisation", self.regularisation, 0.0, 1e12, lo_open=True))
        s(self, "max_weight", check_number("max_weight", self.max_weight, 0.0, 1e300, lo_open=True))
        s(self, "anti_windup", check_number("anti_windup", self.anti_windup, 0.0, 1.0))


@dataclass(frozen=True)
class FeedbackSettings:
    """Collocated feedback ``F_j = -(velocity_gain v + displacement_gain y)`` (N s/m, N/m), velocity smoothing.

    ``velocity_gain="auto"``: the gain of each actuator from the plant by the stated rule of
    :mod:`controllers.gain_rule` (the sampled mass-line stability limit over the gain margin
    ``velocity_gain_margin``), measured when the controller is prepared.
    """

    velocity_gain: float | Sequence[float] | str = 0.0
    displacement_gain: float | Sequence[float] = 0.0
    velocity_filter: float = 0.0
    velocity_gain_margin: float = DEFAULT_GAIN_MARGIN  # GM of velocity_gain="auto"

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "velocity_filter", check_number("velocity_filter", self.velocity_filter, 0.0, 1.0))
        s(
            self,
            "velocity_gain_margin",
            check_number("velocity_gain_margin", self.velocity_gain_margin, 1.0, 1e6, lo_open=True),
        )
        if isinstance(self.velocity_gain, str):
            if self.velocity_gain != "auto":
                raise ValueError(
                    f"velocity_gain = {self.velocity_gain!r} is invalid: give a gain in N s/m (one or per actuator) "
                    "or 'auto' (the rule of controllers.gain_rule)"
                )
            if np.any(np.asarray(self.displacement_gain, dtype=np.float64) != 0.0):
                raise ValueError(
                    "velocity_gain='auto' is a rule for velocity feedback alone: set displacement_gain = 0 "
                    "or give velocity_gain as a number"
                )
            if self.velocity_filter >= 1.0:
                raise ValueError("velocity_gain='auto' needs velocity_filter < 1 (1 freezes the velocity estimate)")

    @property
    def auto(self) -> bool:
        """The gain is the rule's (``velocity_gain="auto"``), set when the controller is prepared."""
        return isinstance(self.velocity_gain, str)

    def gains(self, n_act: int) -> tuple[np.ndarray, np.ndarray]:
        """Per-actuator ``(velocity_gain, displacement_gain)`` arrays (zero velocity gains under ``"auto"``)."""
        vg = np.zeros(n_act) if self.auto else np.asarray(self.velocity_gain, dtype=np.float64)
        vg = np.broadcast_to(vg, (n_act,)).copy()
        pg = np.broadcast_to(np.asarray(self.displacement_gain, dtype=np.float64), (n_act,)).copy()
        if not (np.all(np.isfinite(vg)) and np.all(np.isfinite(pg))):
            raise ValueError("velocity_gain and displacement_gain must be finite (N s/m, N/m)")
        return vg, pg


_STRUCTURE = ("broadband", "notch", "online_modelling", "force_unit", "error_sensors")
_PARTS = {
    "broadband": BroadbandSettings,
    "notch": NotchSettings,
    "step": StepRuleSettings,
    "feedback": FeedbackSettings,
    "modelling": ModellingSettings,
    "identification": IdentificationSettings,
}
_FLAT_PREFIX = {"modelling": "modelling_", "identification": "identification_"}


def flat_keys(parts: dict[str, type]) -> dict[str, tuple[str, str]]:
    """Flat keyword -> ``(part, field)`` for every field of the parts' dataclasses ``parts`` (part -> class).

    A field's flat name is its ``metadata["flat"]`` if it has one, else the field's name with
    the part's prefix (``modelling_``, ``identification_``; none for the other parts).
    """
    keys: dict[str, tuple[str, str]] = {}
    for part, cls in parts.items():
        for f in dataclasses.fields(cls):
            flat = f.metadata.get("flat", _FLAT_PREFIX.get(part, "") + f.name)
            if flat in keys:
                raise ValueError(f"flat keyword {flat!r} names both {keys[flat]} and {(part, f.name)}")
            keys[flat] = (part, f.name)
    return keys


# flat keyword -> (part, field), from the parts' dataclasses (their fields and defaults: the one list)
FLAT_KEYS: dict[str, tuple[str, str]] = flat_keys(_PARTS)
_NOTCH_STEP = {"notch_step_size": "fixed", "notch_beta": "versiera"}


def _why_not(key: str, broadband: bool, notch: bool, modelling: bool, rule: str) -> str | None:
    """Why flat keyword ``key`` does not apply to the structure (None if it does)."""
    part = FLAT_KEYS[key][0]
    if part == "broadband" and not broadband:
        return f"{key} configures the broadband filter and this controller has none (broadband=False)"
    if (part == "notch" or key in ("notch_step_size", "notch_beta", "notch_momentum")) and not notch:
        return f"{key} configures the notch filter and this controller has none (notch=False)"
    if part in ("step", "identification") and not (broadband or notch):
        return f"{key} configures an adaptive filter and this controller has none (broadband=False, notch=False)"
    if part == "modelling" and not modelling:
        return f"{key} configures online secondary-path modelling, which is off (online_modelling=False)"
    if key in ("step_size", "notch_step_size") and rule == "versiera":
        return (
            "under step_rule='versiera' the step is beta (1 - 1 / (1 + alpha E)) (Eq. 15); "
            "give beta (and notch_beta), or step_rule='fixed'"
        )
    if key in ("alpha", "beta", "notch_beta", "block_length") and rule == "fixed":
        return f"{key} belongs to the versiera step (Eqs. 14-15) and step_rule='fixed' uses step_size"
    return None


@dataclass(frozen=True)
class ControllerSettings:
    """The whole configuration of a filter controller; a part that does not act is None."""

    broadband: BroadbandSettings | None = None
    notch: NotchSettings | None = None
    step: StepRuleSettings | None = None
    feedback: FeedbackSettings = dataclasses.field(default_factory=FeedbackSettings)
    modelling: ModellingSettings | None = None
    identification: IdentificationSettings = dataclasses.field(default_factory=IdentificationSettings)
    force_unit: float | None = None  # N per force unit; None: m_1 b_c omega_n^2
    # the sensors the filters adapt on (names of the env's sensors); None: every sensor but "te"
    error_sensors: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.error_sensors is not None:
            names = self.error_sensors
            if isinstance(names, str) or not isinstance(names, (Sequence, np.ndarray)) or len(names) == 0:
                raise ValueError(f"error_sensors = {names!r} is invalid: give a non-empty list of sensor names")
            if not all(isinstance(n, str) for n in names) or len(set(names)) != len(names):
                raise ValueError(f"error_sensors = {names!r} is invalid: give distinct sensor names")
            if "te" in names:
                raise ValueError("error_sensors may not hold 'te': the transmission error is a reference, not an error")
            object.__setattr__(self, "error_sensors", tuple(str(n) for n in names))
        if self.modelling is not None and self.broadband is None and self.notch is None:
            raise ValueError("online_modelling needs an adaptive filter (broadband and/or notch)")
        if self.modelling is not None and self.identification.schedule_path:
            raise ValueError(
                "schedule_path and online_modelling both set the path model: choose one (the path over speed "
                "is identified offline, online modelling adapts one model)"
            )
        if self.notch is not None and self.notch.slew_limit is not None and not self.identification.schedule_path:
            raise ValueError(
                "notch_slew_limit reads the tachometer speed of the path over speed: set schedule_path=True"
            )
        if (self.broadband is not None or self.notch is not None) and self.step is None:
            object.__setattr__(self, "step", StepRuleSettings())
        if self.force_unit is not None:
            object.__setattr__(self, "force_unit", check_number("force_unit", self.force_unit, 0.0, 1e9, lo_open=True))

    def error_sensor_names(self, sensors: Sequence[str]) -> tuple[str, ...]:
        """The error sensors among the env's ``sensors``: ``error_sensors``, by default every sensor but ``"te"``."""
        if self.error_sensors is None:
            return tuple(s for s in sensors if s != "te")
        missing = [s for s in self.error_sensors if s not in sensors]
        if missing:
            raise ValueError(f"error_sensors {missing} are not among the env's sensors {list(sensors)}")
        return self.error_sensors

    @classmethod
    def from_flat(cls, defaults: dict[str, Any] | None = None, **given: Any) -> ControllerSettings:
        """Settings from flat keywords ``given`` over a controller's ``defaults``.

        A keyword in ``given`` that does not apply to the structure (``broadband``, ``notch``,
        ``step_rule``, ``online_modelling``) raises ``ValueError`` saying why; a default that
        does not apply is dropped.
        """
        defaults = dict(defaults or {})
        unknown = sorted(set(given) - set(FLAT_KEYS) - set(_STRUCTURE))
        if unknown:
            raise ValueError(
                f"unknown controller setting(s) {unknown}: allowed are {sorted(set(FLAT_KEYS) | set(_STRUCTURE))}"
            )
        merged = {**defaults, **given}
        broadband = _flag("broadband", merged.get("broadband", False))
        notch = _flag("notch", merged.get("notch", False))
        modelling = _flag("online_modelling", merged.get("online_modelling", False))
        rule = merged.get("step_rule", StepRuleSettings.rule)
        parts: dict[str, dict[str, Any]] = {p: {} for p in _PARTS}
        for key, v in merged.items():
            if key in _STRUCTURE:
                continue
            why = _why_not(key, broadband, notch, modelling, rule)
            if key == "velocity_gain_margin" and merged.get("velocity_gain") != "auto":
                why = "the gain margin belongs to the rule velocity_gain='auto' and velocity_gain is a number"
            if why is not None:
                if key in given:
                    raise ValueError(f"{key} = {v!r} does not apply: {why}")
                continue
            part, name = FLAT_KEYS[key]
            parts[part][name] = v
        adaptive = broadband or notch
        return cls(
            broadband=BroadbandSettings(**parts["broadband"]) if broadband else None,
            notch=NotchSettings(**parts["notch"]) if notch else None,
            step=StepRuleSettings(**parts["step"]) if adaptive else None,
            feedback=FeedbackSettings(**parts["feedback"]),
            modelling=ModellingSettings(**parts["modelling"]) if modelling else None,
            identification=IdentificationSettings(**parts["identification"]),
            force_unit=merged.get("force_unit"),
            error_sensors=merged.get("error_sensors"),
        )


def mesh_orders(harmonics: int, subharmonic_denominator: int = 1) -> np.ndarray:
    """Mesh orders ``m / M`` for ``m = 1 .. H M``: harmonics 1..H and their ``1/M`` fractions."""
    for name, v in (("harmonics", harmonics), ("subharmonic_denominator", subharmonic_denominator)):
        check_integer(name, v, 1, 64)
    M = int(subharmonic_denominator)
    return np.arange(1, harmonics * M + 1, dtype=np.float64) / M
