"""Controller variants of ``benchmarks/reconvergence.py``, a ``gear-bench scenarios --plugin`` file.

``notch-fxlms`` with other step sizes (``notch-fxlms@<step>``) and with the inner velocity feedback of
``vsmfxlms+vfb`` (``velocity_gain="auto"``, :mod:`controllers.gain_rule`; ``notch-fxlms+vfb@<step>``), each on
top of the controller's preset at the episode's speed.
"""

from __future__ import annotations

import controllers
from controllers.registry import register

STEPS = (0.002, 0.003, 0.004, 0.005, 0.006)


def _variant(name: str, **settings):
    def factory(**kwargs):
        return controllers.make(name, **{**kwargs, **settings})

    return factory


for _step in STEPS:
    register(f"notch-fxlms@{_step:g}", _variant("notch-fxlms", step_size=_step))
    register(f"notch-fxlms+vfb@{_step:g}", _variant("notch-fxlms", step_size=_step, velocity_gain="auto"))
