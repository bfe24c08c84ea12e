"""The benchmark runner: standard episodes, metrics, parallel resumable runs, the paper-style report.

``gear-bench run`` scores every registered controller on the standard episodes
(:mod:`gear_bench.episodes`) with the metrics of :mod:`gear_bench.metrics` and writes
``results.csv``, ``results.json`` and ``report.md`` (figures and the claims table C1-C10).
"""

__all__ = ["__version__"]
__version__ = "0.1.0"
