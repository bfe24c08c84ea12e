"""``gear-bench sizing``: the actuator each controller would need on the realistic rig.

:mod:`.plan` (the actuator grid, what each point is made of, the tasks), :mod:`.report`
(the smallest actuator reaching the housing target: ``sizing.md``, ``sizing.csv``) and
:mod:`.cli` (the subcommand's flags).
"""
