"""Typed records of the filter kernel: its configuration (immutable) and its state (arrays, in place).

Every record is a :class:`typing.NamedTuple`, which numba compiles as a typed tuple: a field
is read by name (``cfg.notch.rule.beta``), with no index constants. Scalars in a
configuration record are fixed for the controller's life; everything the kernel changes
lives in arrays (a scalar that changes is a one-element array). The fields must always have
the same types (``bool``, ``int``, ``float``, C-contiguous arrays of fixed dtype and
dimension), so that all controllers share one compiled kernel:
:func:`~controllers.kernel.build.kernel_config` and :func:`new_state` coerce them. Records are
built by field name, so a field added to a record is added where it is built, by name.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "StepRule",
    "BroadbandConfig",
    "NotchConfig",
    "FeedbackConfig",
    "ModellingConfig",
    "PathScheduleConfig",
    "KernelConfig",
    "TapLine",
    "KernelState",
    "new_state",
    "REF_IMC",
    "REF_SENSOR",
    "REF_CHANNELS",
    "NORM_NONE",
    "NORM_ORDER",
    "NORM_MATRIX",
    "HARMONIC_FIR",
    "HARMONIC_PHASOR",
]

# broadband reference x_r (Eq. 10): internal-model disturbance, the error sensors, other channels
REF_IMC = 0
REF_SENSOR = 1
REF_CHANNELS = 2
# notch normalisation: none, per order (NLMS), matrix (Newton-like)
NORM_NONE = 0
NORM_ORDER = 1
NORM_MATRIX = 2
# the source of the online harmonic matrix: the online FIR's response, or a direct estimate at the orders
HARMONIC_FIR = 0
HARMONIC_PHASOR = 1


class StepRule(NamedTuple):
    """The step size of one weight set: fixed ``mu`` or the (block-weighted) versiera rule (Eqs. 14-15)."""

    versiera: bool
    mu: float  # fixed step
    beta: float  # versiera: mu(n) = beta (1 - 1 / (1 + alpha E(n)))
    alpha: float


class BroadbandConfig(NamedTuple):
    """Broadband FxLMS (Eqs. 10-12): reference channels, filter length, update rule."""

    on: bool
    n_ref: int  # R reference channels
    length: int  # L_W taps per filter
    ref_length: int  # L_X = max(L_S, L_W): taps kept of the reference line
    reference: int  # REF_IMC, REF_SENSOR or REF_CHANNELS
    ref_idx: np.ndarray  # int64 (R,): observation index of each reference channel (REF_SENSOR, REF_CHANNELS)
    rule: StepRule
    normalised: bool  # NLMS: mu / (eps + power of the filtered references)
    momentum: float  # eta of Eq. 22
    leakage: float  # lambda: w <- (1 - lambda) w ...


class NotchConfig(NamedTuple):
    """Multi-band notch FxLMS on mesh orders (Eqs. 9, 13) with its harmonic transfer matrix."""

    on: bool
    n_orders: int
    recursion: bool  # orders are integer multiples of base_order: sin/cos by angle addition
    base_order: float
    multiples: np.ndarray  # int64 (orders,): order / base_order
    harmonic: np.ndarray  # (orders, 2, K J orders 2): C above tolerance (else 0); rn += harmonic[m, ab] trig[m, ab]
    order_power: np.ndarray  # (orders,): sum_mkj |C_mkjo|^2 / 2, per-order normalisation
    newton: np.ndarray  # (2 J O, 2 J O): (C^T C / 2 + (rho + eps) I)^-1, matrix normalisation
    rule: StepRule
    normalisation: int  # NORM_NONE, NORM_ORDER or NORM_MATRIX
    momentum: float
    leakage: float
    effort: float  # rho: gradient of mean(e^2) + rho |w|^2


class FeedbackConfig(NamedTuple):
    """Inner collocated feedback ``u_fb,j = -(g_j v_k + kp_j e_k)`` (gains in force units per error unit)."""

    on: bool
    sensor: np.ndarray  # int64 (J,): observation index of actuator j's feedback sensor, -1 for none
    velocity_gain: np.ndarray  # (J,)
    displacement_gain: np.ndarray  # (J,)
    smoothing: float  # a of v <- a v + (1 - a) v_raw


class ModellingConfig(NamedTuple):
    """Online secondary-path modelling with auxiliary white noise; the notch's harmonic matrix from the online FIR."""

    on: bool
    step_size: float  # mu_s
    normalised: bool
    harmonic: bool  # the notch's harmonic matrix follows the online FIR (controllers.kernel.harmonic_model)
    interval: int  # samples between two recomputations of the harmonic matrix
    source: int  # HARMONIC_FIR (from the online FIR) or HARMONIC_PHASOR (direct estimate of the order gains)
    harmonic_step: float  # NLMS step of the direct estimate (HARMONIC_PHASOR)
    gain_bound: np.ndarray  # (orders,): the largest |dG| of the direct estimate at each order (projection)
    orders: np.ndarray  # (orders,) the notch's mesh orders
    identified: np.ndarray  # (orders, 2, K J orders 2): the identified notch table (NotchConfig.harmonic)
    lti0: np.ndarray  # the same layout: the LTI part of the initial FIR model at the start speed


class PathScheduleConfig(NamedTuple):
    """The secondary path over speed (:mod:`controllers.kernel.path_schedule`): one entry per grid speed."""

    on: bool
    speeds: np.ndarray  # (G,) increasing grid speeds Omega
    fir: np.ndarray  # (G, K, J, L_S) FIR taps per grid speed (zero-padded to the longest)
    table: np.ndarray  # (G, orders, 2, K J orders 2): the notch table of each grid speed (NotchConfig.harmonic)
    magnitude: np.ndarray  # (G, 2, orders K J orders): |P|, |Q| of each harmonic block (m, k, j, o)
    phase: np.ndarray  # (G, 2, orders K J orders): their phases, unwrapped along the grid
    order_power: np.ndarray  # (G, orders): NotchConfig.order_power per grid speed
    newton: np.ndarray  # (G, 2 J orders, 2 J orders): NotchConfig.newton per grid speed (matrix normalisation)
    orders: np.ndarray  # (orders,) the notch's mesh orders (the slew bound)
    notch_slew: float  # slew bound of the notch output: S / (2 pi f_mesh(Omega = 1) F_u); 0: off


class KernelConfig(NamedTuple):
    """Everything the kernel reads and never writes."""

    n_err: int  # K error sensors
    n_act: int  # J actuators
    path_length: int  # L_S taps of the secondary-path model
    err_idx: np.ndarray  # int64 (K,): observation index of each error sensor
    phase_at: int  # observation index of sin(Phi) (cos follows)
    block_length: int  # L of Eq. 15
    eps: float  # regularisation of the normalisations
    max_weight: float  # divergence guard
    umax: float  # force limit in force units
    anti_windup: float  # kappa of the back-calculation anti-windup (0: off)
    broadband: BroadbandConfig
    notch: NotchConfig
    feedback: FeedbackConfig
    modelling: ModellingConfig
    path_schedule: PathScheduleConfig


class TapLine(NamedTuple):
    """A circular tap line stored twice (``buf[..., h] = buf[..., h + L]``, newest at ``head``).

    The window ``buf[..., h : h + L]`` is always contiguous, newest first: no shifting.
    """

    buf: np.ndarray
    head: np.ndarray  # int64 (1,)


class KernelState(NamedTuple):
    """Everything the kernel writes: weights, tap lines, histories, status, scratch."""

    sh: np.ndarray  # (K, J, L_S) secondary-path model (adapted online with modelling)
    wb: np.ndarray  # (J, R, L_W) broadband weights
    wb_prev: np.ndarray  # their previous values (momentum)
    wn: np.ndarray  # (J, orders, 2) notch weights [sin, cos]
    wn_prev: np.ndarray
    x: TapLine  # (R, 2 L_X) reference x_r
    u: TapLine  # (J, 2 L_S) broadband output (what the internal model subtracts)
    r: TapLine  # (K, J, R, 2 L_W) broadband filtered references
    v: TapLine  # (J, 2 L_S) auxiliary modelling noise
    energy: np.ndarray  # (L,) error energy history of Eq. 15
    rn: np.ndarray  # (K J orders 2,) notch filtered references of the sample
    trig: np.ndarray  # (orders, 2) sin, cos of each order's phase
    table: np.ndarray  # (max multiple + 1, 2) sin, cos of the multiples of the base phase
    dhat: np.ndarray  # (K,) internal-model disturbance
    velocity: np.ndarray  # (J,) feedback velocity (smoothed backward difference)
    notch_out: np.ndarray  # (J,) notch output of the sample
    fb_prev: np.ndarray  # (J,) last reading of each actuator's feedback sensor (backward difference)
    e: np.ndarray  # (K,) errors of the sample (modelling noise removed)
    grad: np.ndarray  # (L_W,) scratch: broadband gradient
    gv: np.ndarray  # (2 J orders,) scratch: notch gradient
    dv: np.ndarray  # (2 J orders,) scratch: notch direction
    out: np.ndarray  # (J,) the action of the sample, units of the force limit
    excess: np.ndarray  # (J, 2) notch and broadband shares of the clipped excess of the sample (anti-windup)
    n: np.ndarray  # int64 (1,) samples since reset
    phase: np.ndarray  # (2,) unwrapped mesh phase Phi, last wrapped phase
    mu: np.ndarray  # (2,) last step sizes [broadband, notch]
    modelling_error: np.ndarray  # (1,) energy of the modelling error f of the sample
    adapt: np.ndarray  # bool (1,) adaptation on
    diverged: np.ndarray  # bool (1,) the filters diverged (they output nothing)
    model_diverged: np.ndarray  # bool (1,) the online model diverged (modelling stopped)
    speed: np.ndarray  # (1,) the tachometer speed Omega of the sample (path over speed)
    path_speed: np.ndarray  # (1,) the speed the path model was last set for (NaN: not yet)
    harmonic: np.ndarray  # the notch table at the speed (path over speed; else a (1, 2, 1) placeholder)
    order_power: np.ndarray  # (orders,) per-order power at the speed (path over speed)
    newton: np.ndarray  # Newton matrix at the speed (path over speed; else (1, 1))
    model_phase: np.ndarray  # (2,) mesh phase Phi and sample n of the last recomputation of the harmonic matrix
    phasor: np.ndarray  # (K, orders, J + 1, 2): the direct estimate's gain changes (re, im) and disturbance (sin, cos)


def _line(shape: tuple[int, ...]) -> TapLine:
    return TapLine(buf=np.zeros(shape), head=np.zeros(1, dtype=np.int64))


def new_state(cfg: KernelConfig, sh: np.ndarray) -> KernelState:
    """Fresh state (zero weights and lines, adaptation on) with the model ``sh`` (copied)."""
    K, J, Ls = cfg.n_err, cfg.n_act, cfg.path_length
    R, Lw, Lx = cfg.broadband.n_ref, cfg.broadband.length, cfg.broadband.ref_length
    No = cfg.notch.n_orders
    mult = cfg.notch.multiples
    ps = cfg.path_schedule
    own = cfg.modelling.harmonic  # the harmonic matrix is the state's, adapted online from the identified one
    nc = cfg.notch
    return KernelState(
        sh=np.ascontiguousarray(sh, dtype=np.float64).copy(),
        wb=np.zeros((J, R, Lw)),
        wb_prev=np.zeros((J, R, Lw)),
        wn=np.zeros((J, No, 2)),
        wn_prev=np.zeros((J, No, 2)),
        x=_line((R, 2 * Lx)),
        u=_line((J, 2 * Ls)),
        r=_line((K, J, R, 2 * Lw)),
        v=_line((J, 2 * Ls)),
        energy=np.zeros(max(1, cfg.block_length)),
        rn=np.zeros(K * J * No * 2),
        trig=np.zeros((No, 2)),
        table=np.zeros((int(mult.max()) + 1 if No else 1, 2)),
        dhat=np.zeros(K),
        velocity=np.zeros(J),
        notch_out=np.zeros(J),
        fb_prev=np.zeros(J),
        e=np.zeros(K),
        grad=np.zeros(Lw),
        gv=np.zeros(2 * J * No),
        dv=np.zeros(2 * J * No),
        out=np.zeros(J),
        excess=np.zeros((J, 2)),
        n=np.zeros(1, dtype=np.int64),
        phase=np.zeros(2),
        mu=np.zeros(2),
        modelling_error=np.zeros(1),
        adapt=np.ones(1, dtype=np.bool_),
        diverged=np.zeros(1, dtype=np.bool_),
        model_diverged=np.zeros(1, dtype=np.bool_),
        speed=np.full(1, ps.speeds[0] if ps.on else 0.0),
        path_speed=np.full(1, np.nan),
        harmonic=ps.table[0].copy() if ps.on else nc.harmonic.copy() if own else np.zeros((1, 2, 1)),
        order_power=ps.order_power[0].copy() if ps.on else nc.order_power.copy() if own else np.zeros(max(1, No)),
        newton=ps.newton[0].copy() if ps.on else nc.newton.copy() if own else np.zeros((1, 1)),
        model_phase=np.full(2, np.nan),
        phasor=np.zeros((K, No, J + 1, 2) if own else (1, 1, 1, 2)),
    )
