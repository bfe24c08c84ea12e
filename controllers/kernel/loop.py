r"""The per-sample controller (the paper's Fig. 3), the compiled closed loop and the replay loop.

:func:`controller_sample` is one control sample of every filter controller; it reads like
the block diagram: errors and mesh phase in, references, filtered references, adaptation,
outputs, feedback, actuator command out. :func:`run_samples` runs it either with the plant
(:func:`gear_env.plant.plant_sample`, the step ``GearVibrationEnv.step`` runs) for a whole
episode in compiled code (:func:`closed_loop`) or over recorded observations (:func:`replay`,
which ``predict`` uses): one compiled loop, so the controller is compiled (and optimised
by LLVM) once.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from gear_env.borrowed import AddressTable, borrowed, table_args, table_entry
from gear_env.dynamics import N_STATE
from gear_env.jit import KERNEL
from gear_env.plant import PlantState, mesh_phase, plant_sample
from gear_env.schedule import SPEED

from .harmonic_model import phasor_update, state_path, update_harmonic_model
from .parts import feedback_force, filter_outputs, modelling_error, modelling_update, stop_filters
from .path_schedule import follow_speed, limit_notch_slew
from .records import HARMONIC_PHASOR, REF_IMC
from .references import (
    PART,
    broadband_filtered_references,
    imc_disturbance,
    notch_filtered_references,
    notch_references,
    push_reference,
    unwrap_mesh_phase,
)
from .rules import anti_windup_update, broadband_update, clipped_shares, notch_update, weighted_energy

__all__ = ["controller_sample", "run_samples", "closed_loop", "replay", "run_updates", "ReplayEntry"]


@nb.njit(**PART)
def _read_errors(cfg, st, ob):
    """``e_k(n)`` from the observation; returns ``(all finite, sum_k e_k^2)``."""
    finite = True
    esum = 0.0
    for k in range(cfg.n_err):
        v = float(ob[cfg.err_idx[k]])
        if not math.isfinite(v):
            finite = False
        esum += v * v
        st.e[k] = v
    return finite, esum


@nb.njit(**PART)
def _actuator_command(cfg, st, ob, vnoise, it, n):
    """Sum of filters, feedback and modelling noise, clipped; the broadband model's own share.

    ``out_j = clip(y_bj + y_nj + u_fb,j + v_j, +-umax) / umax``. The broadband / internal model
    sees as its output the clipped total minus the notch part (modelled harmonically) minus
    the feedback (part of the identified plant). ``excess[j]`` gets the notch and broadband shares of
    the clipped excess (see :func:`~controllers.kernel.rules.anti_windup_update`).
    """
    J, Ls = cfg.n_act, cfg.path_length
    osm = cfg.modelling.on
    pu = st.u.head[0]
    pv = st.v.head[0]
    if cfg.broadband.on:
        pu = (pu - 1) % Ls
        st.u.head[0] = pu
    if osm:
        pv = (pv - 1) % Ls
        st.v.head[0] = pv
    umax = cfg.umax
    for j in range(J):
        ufb = feedback_force(cfg, st, ob, j, n)
        total = st.out[j] + st.notch_out[j] + ufb
        if osm:
            vj = vnoise[it, j] if it < vnoise.shape[0] else 0.0
            st.v.buf[j, pv] = vj
            st.v.buf[j, pv + Ls] = vj
            total += vj
        clipped_shares(st, j, total, umax)
        if total > umax:
            total = umax
        elif total < -umax:
            total = -umax
        if cfg.broadband.on:
            ueff = total - st.notch_out[j] - ufb
            st.u.buf[j, pu] = ueff
            st.u.buf[j, pu + Ls] = ueff
        st.out[j] = total / umax


# The sample's three stages are compiled as functions of their own (their parts are inlined
# into them): numba's IR inlining and typing grow faster than linearly with the size of the
# function they work on, so three medium functions compile faster than one large one. LLVM then
# inlines all three into the loop (``forceinline``), so no call passes the records' arrays one by one.
STAGE = {**PART, "inline": "never", "forceinline": True}


@nb.njit(**STAGE)
def sample_references(cfg, st, ob):
    """Errors ``e(n)``, mesh phase ``Phi(n)`` (Eq. 9), the references (Eqs. 9-13) and error energy (Eq. 15).

    Returns ``(all errors finite, head of the error-energy history)``.
    """
    bc, nc = cfg.broadband, cfg.notch
    finite, esum = _read_errors(cfg, st, ob)
    Phi = unwrap_mesh_phase(st, ob, cfg.phase_at)
    if cfg.path_schedule.on:  # the path model at the tachometer speed (before its first use of the sample)
        follow_speed(cfg, st)
    if cfg.modelling.on and finite:  # f(n) = e(n) - Sh * v(n) replaces e(n) in every update
        esum = modelling_error(cfg, st)
    if nc.on:
        notch_references(nc, st, Phi)
        notch_filtered_references(nc, st, state_path(cfg))
    if bc.on:
        broadband_filtered_references(cfg, st)
    head = st.n[0] % st.energy.shape[0]
    st.energy[head] = esum if finite else 0.0
    if bc.on and bc.reference == REF_IMC:
        imc_disturbance(cfg, st, ob)
    return finite, head


@nb.njit(**STAGE)
def sample_adaptation(cfg, st, head, finite, diverged):
    """The weight updates (Eqs. 12-15, 22), then the online model (after its last use of the sample): the FIR
    and, every ``interval`` samples, the notch's harmonic matrix from it."""
    n = st.n[0]
    adapt = st.adapt[0]
    bc, nc = cfg.broadband, cfg.notch
    mc = cfg.modelling
    if mc.harmonic and mc.source == HARMONIC_PHASOR and adapt and finite and n > 0:
        phasor_update(cfg, st)  # with the weights that made the last output, before their update
    if adapt and not diverged and n > 0:
        energy = 0.0  # Eq. 15's weighted error energy, once for both weight sets
        if (bc.on and bc.rule.versiera) or (nc.on and nc.rule.versiera):
            energy = weighted_energy(st.energy, head, cfg.block_length)
        if bc.on:
            broadband_update(cfg, st, energy)
        if nc.on:
            notch_update(cfg, st, energy)
    if nc.on and cfg.path_schedule.on:  # the notch within the amplifier's slew rate at the speed
        limit_notch_slew(cfg, st)
    if cfg.modelling.on and adapt and finite and n > 0 and not st.model_diverged[0]:
        modelling_update(cfg, st)
        if cfg.modelling.harmonic and not st.model_diverged[0]:
            update_harmonic_model(cfg, st)


@nb.njit(**STAGE)
def sample_output(cfg, st, ob, vnoise, it, diverged):
    """New reference ``x(n)`` (Eq. 10), outputs and divergence guard, feedback, force limit, anti-windup."""
    n = st.n[0]
    if cfg.broadband.on and not push_reference(cfg.broadband, st, ob):
        diverged = True
    if not filter_outputs(cfg, st):
        diverged = True
    if diverged:
        stop_filters(st)
    _actuator_command(cfg, st, ob, vnoise, it, n)
    if cfg.anti_windup > 0.0 and st.adapt[0] and not diverged:  # the clipped part stops integrating
        anti_windup_update(cfg, st)
    st.n[0] = n + 1


@nb.njit(**PART)
def controller_sample(cfg, st, ob, vnoise, it):
    """One control sample: observation ``ob`` in, action ``st.out`` (units of the force limit) out.

    ``vnoise[it]`` is the auxiliary modelling noise of the sample (force units; rows beyond
    ``vnoise.shape[0]`` inject nothing). References, adaptation, outputs: the paper's Fig. 3.
    """
    finite, head = sample_references(cfg, st, ob)
    diverged = st.diverged[0] or not finite
    sample_adaptation(cfg, st, head, finite, diverged)
    sample_output(cfg, st, ob, vnoise, it, diverged)


@nb.njit(**KERNEL)
def run_samples(
    plant, cfg, st, n_samples, obs_seq, actions, inject, noise, vnoise, rec_states, rec_phase, rec_obs, rec_forces
):
    """``n_samples`` control samples: replay when ``obs_seq`` has rows, else the closed loop with ``plant``.

    Replay: the controller reads ``obs_seq[i]`` and writes its action (units of the force
    limit, before rounding) into ``actions[i]``; ``plant`` is not touched. Closed loop: the
    controller reads ``plant.obs``, its action is rounded to float32 and clipped as
    ``Controller.predict`` does, ``inject`` ((n, J) or (0, J), identification signals, action
    units) is added, the pre-drawn sensor noise row ``noise[i]`` ((n, K) or (0, K)) is the
    plant's noise of sample ``i``, and :func:`gear_env.plant.plant_sample` (the step
    ``GearVibrationEnv.step`` runs) advances the plant; states (if ``rec_states`` has rows),
    phases, observations and forces are recorded; with the path over speed the controller reads the
    tachometer speed from the plant (replay: ``st.speed`` as the caller set it). One function for
    both, so the controller is compiled once. Returns the number of samples done (fewer when the plant diverged).
    """
    # views without reference counting (gear_env.borrowed): the records live for the call
    plant, cfg, st = borrowed(plant), borrowed(cfg), borrowed(st)
    obs_seq, actions, inject, noise, vnoise = borrowed((obs_seq, actions, inject, noise, vnoise))
    rec_states, rec_phase, rec_obs, rec_forces = borrowed((rec_states, rec_phase, rec_obs, rec_forces))
    J = cfg.n_act
    K = plant.codes.shape[0]
    act = st.out  # the action of the sample, rounded and clipped in place
    replaying = obs_seq.shape[0] > 0
    for it in range(n_samples):
        ob = obs_seq[it] if replaying else plant.obs
        if cfg.path_schedule.on and not replaying:  # the tachometer: the speed of the sample just observed
            st.speed[0] = plant.sched_now[SPEED]
        controller_sample(cfg, st, ob, vnoise, it)
        if replaying:
            for j in range(J):
                actions[it, j] = act[j]
            continue
        for j in range(J):
            v = float(np.float32(act[j]))
            if v > 1.0:
                v = 1.0
            elif v < -1.0:
                v = -1.0
            if inject.shape[0] > 0:
                v += inject[it, j]
            act[j] = v
        if noise.shape[0] > 0:
            for k in range(K):
                plant.noise[k] = noise[it, k]
        div, _, _ = plant_sample(plant, act)
        if rec_states.shape[0] > 0:
            for c in range(rec_states.shape[1]):
                rec_states[it, c] = plant.x[c]
        rec_phase[it] = mesh_phase(plant)
        for k in range(K):
            rec_obs[it, k] = plant.obs[k]
        for j in range(J):
            rec_forces[it, j] = plant.u4[plant.act_idx[j]]
        if div:
            return it + 1
    return n_samples


_NO_OBS = np.zeros((0, 1), dtype=np.float32)
_NO_ROWS = np.zeros((0, 1))
_NO_STATES = np.zeros((0, N_STATE))
_NO_PHASES = np.zeros(0)
_DUMMY_PLANT: list[PlantState] = []


def closed_loop(plant, cfg, st, n_samples, inject, noise, vnoise, rec_states, rec_phase, rec_obs, rec_forces):
    """The closed loop of :func:`run_samples`: controller and plant, ``n_samples`` samples in compiled code."""
    return run_samples(
        plant, cfg, st, n_samples, _NO_OBS, _NO_ROWS, inject, noise, vnoise, rec_states, rec_phase, rec_obs, rec_forces
    )


def _replay_args(cfg, st, obs_seq, vnoise, actions):
    if not _DUMMY_PLANT:  # never read; the same types as an env's plant record
        _DUMMY_PLANT.append(PlantState.build(np.zeros(1), np.zeros(2), 1, [0], 1.0, [0], np.zeros(5), np.ones(1), 1, 0))
    n = obs_seq.shape[0]
    return (
        _DUMMY_PLANT[0],
        cfg,
        st,
        n,
        obs_seq,
        actions,
        _NO_ROWS,
        _NO_ROWS,
        vnoise,
        _NO_STATES,
        _NO_PHASES,
        _NO_ROWS,
        _NO_ROWS,
    )


def _replay_table(ptrs):
    """The function that :class:`ReplayEntry`'s cfunc compiles: :func:`run_samples` on the table's arguments
    (``table_args``: :func:`gear_env.borrowed.table_entry`)."""
    run_samples(*table_args(ptrs))


class ReplayEntry:
    """:func:`replay` on fixed records and arrays through a C entry point: a call without numba's type dispatch.

    ``predict`` replays one observation row per call; numba's dispatcher would work out the types
    of the configuration and state records (nested, about a hundred arrays) on every call. This
    entry holds a table of their addresses (:class:`gear_env.borrowed.AddressTable`; the records'
    arrays are written in place, never replaced) and calls a numba ``cfunc`` that rebuilds the
    arguments and runs :func:`run_samples`, the same compiled loop. It keeps the arguments alive.
    ``TypeError`` if an argument has a type the table cannot hold.
    """

    def __init__(self, cfg, st, obs_seq, vnoise, actions):
        self.args = _replay_args(cfg, st, obs_seq, vnoise, actions)
        value_type = nb.typeof(self.args)
        self._table = AddressTable(self.args, value_type)
        self._address = self._table.address
        self._call = table_entry(_replay_table, value_type, **KERNEL)

    def holds(self, cfg, st, obs_seq, vnoise, actions) -> bool:
        """Whether this entry was made for these very objects (their arrays are the table's)."""
        a = self.args
        return a[1] is cfg and a[2] is st and a[4] is obs_seq and a[8] is vnoise and a[5] is actions

    def __call__(self) -> None:
        """The replay of the rows of ``obs_seq`` into ``actions``."""
        self._call(self._address)


def replay(cfg, st, obs_seq, vnoise, actions):
    """The replay of :func:`run_samples`: the controller over recorded observations (n, obs) -> ``actions``."""
    if obs_seq.shape[0]:
        run_samples(*_replay_args(cfg, st, obs_seq, vnoise, actions))


def run_updates(obs_seq, cfg, st, vnoise=None, actions=None):
    """Run the controller (config ``cfg``, state ``st``) over recorded observations -> actions (n, J).

    Offline filtering of recorded data, and the update-alone benchmark (no Python per sample).
    """
    obs_seq = np.ascontiguousarray(obs_seq, dtype=np.float32)
    if actions is None:
        actions = np.empty((obs_seq.shape[0], cfg.n_act))
    if vnoise is None:
        vnoise = np.zeros((0, cfg.n_act))
    replay(cfg, st, obs_seq, vnoise, actions)
    return actions
