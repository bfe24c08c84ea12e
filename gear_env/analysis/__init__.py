"""Nonlinear-dynamics analysis of the gear pair: Poincare sections, Lyapunov exponent, spectra,
a motion-state classifier, bifurcation sweeps and their figures.

Modules (every public name is re-exported here, ``from gear_env.analysis import classify``):

* :mod:`~gear_env.analysis.sections` -- elastic coordinates, Poincare sections with the
  twin-trajectory Lyapunov exponent (compiled), point counts and period detection;
* :mod:`~gear_env.analysis.spectra` -- Poincare-sequence and TE spectra, the 0-1 test;
* :mod:`~gear_env.analysis.classifier` -- the classifier; its module docstring gives every
  threshold and the measurement behind it;
* :mod:`~gear_env.analysis.bifurcation` -- sweeps over the excitation frequency with
  continuation, in parallel processes;
* :mod:`~gear_env.analysis.plots` -- the figures (matplotlib is imported only when drawing).

``gear-dynamics`` (:mod:`gear_env.cli`) is the command line over these.
"""

from .bifurcation import BifurcationResult, bifurcation_sweep, parse_omega_range
from .classifier import K_CHAOS, LYAP_TOL, Classification, classify, classify_series
from .plots import plot_bifurcation, plot_state, plot_waterfall
from .sections import (
    PERIOD_MAX,
    POINT_TOL,
    SAMPLES_PER_MESH,
    count_distinct,
    detect_period,
    elastic_coordinates,
    elastic_matrix,
    lyapunov_exponent,
    make_system,
    poincare_section,
    scaled_transmission_error,
    te_history,
    twin_sections,
)
from .spectra import amplitude_spectrum, rational_distance, sequence_spectrum, zero_one_test

__all__ = [
    "SAMPLES_PER_MESH",
    "POINT_TOL",
    "PERIOD_MAX",
    "LYAP_TOL",
    "K_CHAOS",
    "elastic_matrix",
    "elastic_coordinates",
    "make_system",
    "twin_sections",
    "poincare_section",
    "lyapunov_exponent",
    "detect_period",
    "count_distinct",
    "sequence_spectrum",
    "amplitude_spectrum",
    "rational_distance",
    "zero_one_test",
    "Classification",
    "classify",
    "classify_series",
    "BifurcationResult",
    "bifurcation_sweep",
    "parse_omega_range",
    "scaled_transmission_error",
    "te_history",
    "plot_state",
    "plot_bifurcation",
    "plot_waterfall",
]
