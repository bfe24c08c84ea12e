r"""Secondary-path identification against the gear environment, and its file format.

The secondary path ``S_kj`` maps actuator ``j``'s force (in force units ``F_u`` N) to error
sensor ``k`` (unit ``b_c``) around the operating point. It is identified on a *separate copy*
of the environment (the same :class:`gear_env.config.EnvConfig`, with at least one mesh-phase
harmonic), never on the episode's own env:

1. run ``n_samples`` with the operating-point controller only (zero force, or the fixed
   feedback of a hybrid) from ``reset(seed)``: ``e0 = d``;
2. for each actuator ``j`` run the same episode (same seed: same start, same sensor noise)
   with zero-mean Gaussian white noise ``v_j`` of RMS ``injection_rms`` N added to actuator
   ``j``: ``e_j``. The difference ``e_j - e0 = S_.j * v_j`` (+ the nonlinear part and, once a
   chaotic trajectory separates from the reference one, an uncorrelated residue);
3. least-squares FIR (Wiener-Hopf, Toeplitz solve of the input autocorrelation) of
   ``max_taps`` taps per pair, the observation after the step of a force regressed on that
   force and the ones before it; tap ``i`` is the delay ``i + 1`` samples (the force of a
   sample acts on the next observation: ``e(n) = sum_i S[i] u(n - 1 - i)``, the kernel's
   convention);
4. the length is chosen from the measured decay: the shortest ``L`` whose tail energy (above
   the noise floor estimated from the last quarter of taps) is below ``tail_tolerance`` of the
   total, capped by ``max_length`` (the cost of every filtered reference is ``O(L)``); the
   truncated energy is recorded;
5. the harmonic gain/phase matrix for any mesh order ``o``,
   ``G_kjo = sum_i h_kj[i] exp(-1j o omega_0 (i + 1))``, ``omega_0 = 2 pi / samples_per_mesh``,
   is evaluated on the *untruncated* estimate (exact for tones whatever ``L``), or measured by
   sine injection when ``harmonic_orders`` are given.

The cost (samples run on the copy, injected RMS force, plant time) is stored with the result.
Results are cached in-process by configuration (and on disk with ``cache_dir`` or
``$GEAR_AVC_CACHE``). Files: ``.npz`` (arrays plus a JSON header).

Over speed (:mod:`~controllers.identification.over_speed`): the same identification at a grid of
constant speeds, one cached object, for filters that follow the speed.

Modules: :mod:`~controllers.identification.path` (the result and its file),
:mod:`~controllers.identification.estimate` (steps 3-5 on recorded signals),
:mod:`~controllers.identification.identify` (the runs on the copy, the caches). The
dependency is one-way: the adaptive filters call this package; it runs controllers through
their ``predict``/``rollout_compiled`` methods and imports no controller class.
"""

from .identify import clear_cache, identification_config, identify_secondary_path, resolve_cache_dir
from .over_speed import PathOverSpeed, identify_path_over_speed, speed_grid, speed_range
from .path import SecondaryPath, default_force_unit

__all__ = [
    "SecondaryPath",
    "identify_secondary_path",
    "PathOverSpeed",
    "identify_path_over_speed",
    "speed_grid",
    "speed_range",
    "identification_config",
    "clear_cache",
    "resolve_cache_dir",
    "default_force_unit",
]
