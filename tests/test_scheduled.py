"""The filter bank scheduled by the tachometer speed (controllers.scheduled)."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers.scheduled import SpeedScheduled, _hand_over, current_speed
from gear_env.env import GearVibrationEnv


@pytest.fixture(scope="module")
def env():
    return GearVibrationEnv(excitation_frequency=0.52)


def test_at_a_constant_speed_the_bank_is_its_one_filter(env):
    plain = controllers.make("vsmfxlms", env=env)
    plain.prepare(env, 0)
    a = controllers.run_episode(plain, env, 600, 0)
    bank = controllers.make("vsmfxlms-scheduled", env=env, segment_periods=3)
    cost = bank.prepare(env, 0)
    assert cost["speeds"] == 1 and cost["samples"] > 0
    b = controllers.run_episode(bank, env, 600, 0)
    np.testing.assert_array_equal(a.forces, b.forces)  # 10 segments of 60 samples = one episode of 600
    c = controllers.run_episode(bank, env, 200, 0, fast=False)  # the predict path
    np.testing.assert_array_equal(c.forces, a.forces[:200])
    assert bank.info["speeds"] == [0.52] and bank.info["switches"] == 0 and current_speed(env) == 0.52


def test_grid_anchored_at_the_start_speed(env):
    bank = SpeedScheduled(env, "vsmfxlms", speed_step=0.1)
    assert bank.grid_speed(0) == 0.52 and bank.grid_speed(3) == 0.82 and bank.grid_speed(-10) == 0.05
    assert bank._grid_index(0.75) == 2
    with pytest.raises(ValueError, match="speed_step"):
        SpeedScheduled(env, speed_step=0.0)
    with pytest.raises(ValueError, match="segment_periods"):
        SpeedScheduled(env, segment_periods=0)


def test_hand_over_keeps_the_weights_and_the_own_path(env):
    bank = SpeedScheduled(env, "vsmfxlms", speed_step=0.02)
    old, new = bank._member(0), bank._member(1)  # 0.52 and 0.54: the same structure
    controllers.run_episode(old, env, 400, 0)
    assert np.any(old.weights["notch"] != 0)
    sh_new = new.secondary_path_model
    _hand_over(old, new)
    np.testing.assert_array_equal(new.weights["notch"], old.weights["notch"])
    np.testing.assert_array_equal(new.secondary_path_model, sh_new)
    assert not np.array_equal(sh_new, old.secondary_path_model)


def test_identification_holds_a_schedule_at_its_start():
    from controllers.identification import identification_config

    ramp = GearVibrationEnv(excitation_frequency=0.4, schedule={"excitation_frequency": [(50, 0.4), (1450, 2.6)]})
    cfg = identification_config(ramp)
    assert cfg.schedule is None and cfg.excitation_frequency == 0.4
    step = GearVibrationEnv(excitation_frequency=0.52, schedule={"load_factor": [(200, 1.0), (201, 1.5)]})
    held = identification_config(step).schedule
    assert dict(held)["load_factor"] == ((0.0, 1.0),)
    late = GearVibrationEnv(excitation_frequency=0.52, schedule={"bearing1_stiffness_factor": [(0.0, 0.8)]})
    assert dict(identification_config(late).schedule)["bearing1_stiffness_factor"] == ((0.0, 0.8),)


def test_hand_over_between_filters_on_different_references_starts_the_broadband_set_afresh(env):
    # the presets tuned at two speeds may put the broadband taps on different references (the realistic rig's
    # vsmfxlms: the measured error at 0.52, the internal-model disturbance at 1.05): taps on one reference are
    # another filter on the other, so only the notch weights (force amplitudes at the same orders) go over
    old = controllers.make("vsmfxlms", env=env, reference="sensor")
    new = controllers.make("vsmfxlms", env=env, reference="imc")
    controllers.run_episode(old, env, 400, 0)
    assert np.any(old.weights["broadband"] != 0) and np.any(old.weights["notch"] != 0)
    _hand_over(old, new)
    np.testing.assert_array_equal(new.weights["notch"], old.weights["notch"])
    assert not np.any(new.weights["broadband"])
    other_orders = controllers.make("vsmfxlms", env=env, harmonics=2, subharmonic_denominator=2)
    _hand_over(old, other_orders)  # orders 0.5, 1, 1.5, 2 against 1-4: the same shape, other forces
    assert not np.any(other_orders.weights["notch"])


def test_the_banks_filters_take_their_clipped_excess_out_of_their_weights():
    # over a ramp a filter meets speeds where its path model is poor and runs into the force limit: without
    # anti-windup its weights wound up past the limit until the guard stopped the bank (paper rig, run-down)
    weak = GearVibrationEnv(excitation_frequency=0.52, force_limit=100.0)
    peaks = {}
    for kw in ({}, {"anti_windup": 0.0}):
        bank = controllers.make("vsmfxlms-scheduled", env=weak, **kw)
        bank.prepare(weak, 0)
        controllers.run_episode(bank, weak, 3000, 0)
        member = bank.bank[bank.active]
        peaks[member.settings.step.anti_windup] = np.abs(member.weights["notch"]).max() * member.force_unit
    assert peaks[1.0] <= 2.0 * 100.0  # a force amplitude the actuator can apply
    assert peaks[0.0] > 10.0 * 100.0  # wound up
