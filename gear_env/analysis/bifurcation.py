"""Bifurcation sweeps over the excitation frequency, with continuation, in parallel processes.

Each sweep direction ("up", "down") walks its frequencies in order, every point starting from
the previous point's final state; per point it keeps the Poincare TE and the TE amplitude
spectrum of the recorded mesh periods (20 samples per mesh period). :func:`parse_omega_range`
reads the ``--omega`` text of ``gear-dynamics``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..dynamics import STATUS_OK
from ..metrics import amplitude_spectrum
from ..params import GearParams
from .sections import (
    PERIOD_MAX,
    POINT_TOL,
    SAMPLES_PER_MESH,
    SUBSTEPS,
    check_counts,
    count_distinct,
    detect_period,
    elastic_coordinates,
    make_system,
    resolve_burn_in,
    scaled_transmission_error,
)

__all__ = ["BifurcationResult", "bifurcation_sweep", "parse_omega_range"]

SWEEP_BURN_IN_PERIODS = 500  # default burn-in per frequency of a sweep


def parse_omega_range(text: str) -> np.ndarray:
    """``"a:b:h"`` (inclusive of ``b``), ``"a,b,c"`` or ``"a"`` -> array of excitation frequencies."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(t) for t in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, h = parts
            if h <= 0 or b < a:
                raise ValueError
            n = int(math.floor((b - a) / h + 1e-9)) + 1
            values = a + h * np.arange(n)
        else:
            values = np.array([float(t) for t in text.split(",") if t.strip()])
    except ValueError:
        raise ValueError(
            f"invalid frequency range {text!r}: use 'start:stop:step' (step > 0, "
            "stop >= start), a comma list or one value"
        ) from None
    values = np.round(values, 10)
    if values.size == 0 or np.any(values <= 0.0) or np.any(values > 20.0) or not np.all(np.isfinite(values)):
        raise ValueError(f"invalid frequency range {text!r}: frequencies must lie in (0, 20]")
    return values


def _sweep_chunk(
    params: GearParams | None,
    frequencies: np.ndarray,
    burn_in_periods: int,
    record: int,
    substeps: int,
    first_burn_in_periods: int,
    queue: Any = None,
) -> tuple[np.ndarray, ...]:
    """Sequential continuation over ``frequencies``: each point starts from the previous final state."""
    n = len(frequencies)
    te = np.full((n, record), np.nan)
    m = record * SAMPLES_PER_MESH // 2 + 1
    amp = np.full((n, m), np.nan)
    pts = np.zeros(n, dtype=np.int64)
    per = np.zeros(n, dtype=np.int64)
    x: np.ndarray | None = None
    for i, om in enumerate(frequencies):
        system = make_system(params, float(om), substeps)
        n_burn = burn_in_periods
        if x is None:  # first point, or restart after a divergence
            x, n_burn = system.static_equilibrium(), first_burn_in_periods
        xt, _, _, status = system.run(x, n_burn * SAMPLES_PER_MESH, record=False)
        if status == STATUS_OK:
            xr, rec, _, status = system.run(xt, record * SAMPLES_PER_MESH, step=0, record=True)
        if status != STATUS_OK:
            x = None
        else:
            x = xr
            y = scaled_transmission_error(system, rec)
            z = elastic_coordinates(rec[SAMPLES_PER_MESH - 1 :: SAMPLES_PER_MESH], system.params, system.p)
            te[i] = z[:, 0]
            amp[i] = amplitude_spectrum(y, SAMPLES_PER_MESH)[1]
            pts[i] = count_distinct(z, POINT_TOL, cap=PERIOD_MAX)
            per[i] = detect_period(z) or 0
        if queue is not None:
            queue.put(1)
    return te, amp, pts, per


@dataclass
class BifurcationResult:
    """Poincare points and TE spectra of a sweep in one direction (frequencies in sweep order)."""

    excitation_frequencies: np.ndarray  # (n,)
    direction: str  # "up" or "down"
    poincare_te: np.ndarray  # (n, record) scaled TE at the section, NaN where diverged
    spectrum_freq: np.ndarray  # (m,) frequency in multiples of the mesh frequency
    spectrum: np.ndarray  # (n, m) amplitude spectrum of the TE (static deflections), Hann window
    points: np.ndarray  # (n,) distinct Poincare points (PERIOD_MAX + 1 = more)
    period: np.ndarray  # (n,) detected period, 0 = none

    @property
    def omegas(self) -> np.ndarray:
        """The old name of :attr:`excitation_frequencies` (kept for existing scripts)."""
        return self.excitation_frequencies


def _check_sweep(frequencies: np.ndarray, directions: tuple[str, ...], checks: tuple) -> np.ndarray:
    frequencies = np.unique(np.asarray(frequencies, dtype=np.float64))
    if frequencies.size == 0:
        raise ValueError("excitation_frequencies is empty")
    for d in directions:
        if d not in ("up", "down"):
            raise ValueError(f"direction {d!r} is invalid: it must be 'up' or 'down'")
    if not directions:
        raise ValueError("directions is empty: give 'up', 'down' or both")
    check_counts(*checks)
    return frequencies


def bifurcation_sweep(
    params: GearParams | None,
    excitation_frequencies: np.ndarray,
    *,
    directions: tuple[str, ...] = ("up",),
    burn_in_periods: int = SWEEP_BURN_IN_PERIODS,
    record: int = 200,
    substeps: int = SUBSTEPS,
    jobs: int = 1,
    first_burn_in_periods: int | None = None,
    progress: bool = False,
    transient: int | None = None,
    first_transient: int | None = None,
) -> dict[str, BifurcationResult]:
    """Bifurcation data over ``excitation_frequencies`` with continuation, for each sweep direction.

    In each direction ("up", "down") every point starts from the previous point's final state
    (after ``burn_in_periods`` mesh periods; the first point starts from the static equilibrium
    with ``first_burn_in_periods``, default ``3 * burn_in_periods``). ``record`` mesh periods
    are kept per point: the Poincare points and the TE amplitude spectrum at 20 samples per
    mesh period. The directions run in parallel processes (joblib); with ``jobs`` larger than
    the number of directions each direction is also cut into contiguous pieces, each restarting
    from the static equilibrium. ``progress`` shows a tqdm bar (one tick per frequency).
    ``transient`` and ``first_transient`` are the deprecated names of ``burn_in_periods`` and
    ``first_burn_in_periods``.
    """
    burn_in_periods, name = resolve_burn_in(burn_in_periods, transient, SWEEP_BURN_IN_PERIODS)
    if first_transient is not None:
        first_burn_in_periods, _ = resolve_burn_in(
            first_burn_in_periods, first_transient, None, old="first_transient", new="first_burn_in_periods"
        )
    frequencies = _check_sweep(
        excitation_frequencies,
        directions,
        ((name, burn_in_periods, 0), ("record", record, 16), ("jobs", jobs, 1), ("substeps", substeps, 1)),
    )
    first = 3 * burn_in_periods if first_burn_in_periods is None else int(first_burn_in_periods)
    pieces = max(1, jobs // len(directions))
    tasks = []
    for d in directions:
        order = frequencies if d == "up" else frequencies[::-1]
        for c in np.array_split(order, min(pieces, len(order))):
            tasks.append((d, c))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(frequencies) * len(directions), desc="bifurcation", unit="pt")
    args = (burn_in_periods, record, substeps, first)
    if jobs == 1 or len(tasks) == 1:
        results = [_sweep_chunk(params, c, *args, _BarQueue(bar) if bar is not None else None) for _, c in tasks]
    else:
        results = _run_parallel(params, tasks, args, min(jobs, len(tasks)), bar)
    if bar is not None:
        bar.close()
    freq = np.fft.rfftfreq(record * SAMPLES_PER_MESH, d=1.0 / SAMPLES_PER_MESH)
    out: dict[str, BifurcationResult] = {}
    for d in directions:
        parts = [r for (dd, _), r in zip(tasks, results, strict=True) if dd == d]
        out[d] = BifurcationResult(
            excitation_frequencies=frequencies if d == "up" else frequencies[::-1],
            direction=d,
            poincare_te=np.concatenate([p[0] for p in parts]),
            spectrum_freq=freq,
            spectrum=np.concatenate([p[1] for p in parts]),
            points=np.concatenate([p[2] for p in parts]),
            period=np.concatenate([p[3] for p in parts]),
        )
    return out


class _BarQueue:
    """A queue-like ``put`` that ticks a progress bar in this process."""

    def __init__(self, bar: Any) -> None:
        self.bar = bar

    def put(self, n: int) -> None:
        self.bar.update(n)


def _run_parallel(params: GearParams | None, tasks: list, args: tuple, n_jobs: int, bar: Any) -> list:
    """The sweep pieces in ``n_jobs`` joblib processes; the workers tick ``bar`` through a queue."""
    import multiprocessing as mp
    import threading

    from joblib import Parallel, delayed

    manager = mp.Manager() if bar is not None else None
    queue = manager.Queue() if manager is not None else None
    stop = threading.Event()

    def drain() -> None:
        while not stop.is_set() or not queue.empty():
            try:
                bar.update(queue.get(timeout=0.1))
            except Exception:  # queue.Empty
                pass

    thread = None
    if queue is not None:
        thread = threading.Thread(target=drain, daemon=True)
        thread.start()
    try:
        results = Parallel(n_jobs=n_jobs)(delayed(_sweep_chunk)(params, c, *args, queue) for _, c in tasks)
    finally:
        stop.set()
        if thread is not None:
            thread.join()
        if manager is not None:
            manager.shutdown()
    return results
