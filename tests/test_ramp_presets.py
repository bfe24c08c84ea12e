"""Presets that hold over a speed ramp: the paper rig's notch-fxlms follows the path over speed."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers.presets import preset_frequencies, preset_kwargs
from gear_env.env import GearVibrationEnv


def test_the_paper_rigs_notch_fxlms_follows_the_path_over_speed_from_2p49():
    # with the harmonic matrix of its start speed alone the notch filter grows until its guard stops it on the
    # paper rig's run-down 2.6 -> 0.4 (which runs the entry tuned at 2.49): the path turns by up to 180 degrees
    assert 2.49 in preset_frequencies("notch-fxlms", "standard")
    assert preset_kwargs("notch-fxlms", 2.49, "standard")["schedule_path"] is True


@pytest.mark.parametrize("frequency", [2.49])
def test_at_a_constant_speed_the_path_over_speed_changes_nothing(frequency):
    env = GearVibrationEnv(excitation_frequency=frequency)
    forces = []
    for schedule_path in (False, True):
        ctrl = controllers.make("notch-fxlms", env=env, schedule_path=schedule_path)
        ctrl.prepare(env, 0)
        forces.append(controllers.run_episode(ctrl, env, 2000, 0).forces)
    assert np.any(forces[0] != 0)
    np.testing.assert_array_equal(forces[0], forces[1])
