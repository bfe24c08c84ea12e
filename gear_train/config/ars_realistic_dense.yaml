# The realistic rig's shipped `rl`: controllers/rl/models/ars_realistic (velocity feedback 1e4 / 3e4 / 3e3 N s/m with
# a harmonic feedforward in the 0.4 / 0.52 / 2.0 bands) warm-started (init_model) onto 22 speed bands over the whole
# range 0.4-2.6, trained with per-band credit and scored on the housing's mesh orders:
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic_dense.yaml \
#     --frequencies 0.4 0.52 0.62 0.72 0.82 0.92 1.05 1.15 1.25 1.35 1.45 1.55 1.65 1.75 1.85 2.0 2.1 2.2 2.3 2.4 2.49 2.6
# (one training frequency at every band centre; controllers/rl/models/ars_realistic_dense).
# credit: bands (gear_train.band_credit): each band's columns step along the return at its own speeds, not the mean
# over all 22, whose other 21 frequencies would be noise to it; the feedforward is then a table over speed, which a
# ramp reads from the tachometer (the bands' Gaussian weights interpolate between the centres).
# score: orders: the fixed-frequency cost counts the housing accelerometers' mesh-order 1-3 power over an uncontrolled
# row's (gear_train.ars.order_power), the benchmark's housing_acc_orders_change_db.
# No training ramps: the batched ramp is a sweep over one 15 ms episode (gear_train.ars.ramp_schedule), far faster than
# the scenario set's run-ups, and it reaches each band for a few per cent of its samples.
n_timesteps: 39270000       # env steps: 70 updates of 2 n_delta + 1 rows x 22 frequencies x 1500 samples (linear decay)
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
score: orders
score_orders: 3
credit: bands
features:
  harmonics: 4
  error_history: 0
  action_history: 0
  action_scale: 1.0
  reward_clip: 10.0
  speed: true
  speed_bands: [0.4, 0.52, 0.62, 0.72, 0.82, 0.92, 1.05, 1.15, 1.25, 1.35, 1.45, 1.55, 1.65, 1.75, 1.85, 2.0, 2.1, 2.2,
                2.3, 2.4, 2.49, 2.6]
  speed_band_width: 0.05
  # N s/m: the realistic rig's velocity-feedback preset (controllers/presets.py, PRESETS["realistic"])
  velocity_gain: [[0.52, 10000.0], [1.05, 30000.0], [2.49, 3000.0]]
env_kwargs: {reward: normalised}
n_delta: 8
learning_rate: 0.02
learning_rate_final: 0.005  # linear decay over n_timesteps
delta_std: 0.02
delta_std_final: 0.01
zero_policy: true           # then replaced by init_model's weights (the new bands' columns zero)
init_model: controllers/rl/models/ars_realistic
