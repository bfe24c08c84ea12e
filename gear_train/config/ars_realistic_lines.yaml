# Step 3 of the realistic rig's `rl`: the shipped ars_realistic_dense (steps 1-2) with tracked lines added
# (controllers.rl.lines): each housing accelerometer's mesh-order lines 1-3, demodulated at the tachometer's
# phase and low-passed over 8 mesh periods, banded like the references. The lines' columns start at zero
# (gear_train.warm_start), so the run starts at the shipped policy; with per-band credit each band learns its
# narrowband feedback from its own speeds.
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic_lines.yaml \
#     --frequencies <the 22 band speeds> ...
n_timesteps: 60000000       # env steps: about 107 updates of 2 n_delta + 1 rows x 22 frequencies x 1500 samples (linear decay)
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
score: orders+total         # the geometric mean of the orders cost and the total cost (gear_train.ars)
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
  line_orders: 3
  line_periods: 8.0
  line_sensors: [ahy1, ahy2]  # the housing accelerometers (the score's sensors)
  line_scale: 0.03            # their uncontrolled whine is 0.05-0.2 in the observation: lines of a few units
env_kwargs: {reward: normalised}
n_delta: 8
learning_rate: 0.02
learning_rate_final: 0.005  # linear decay over n_timesteps
delta_std: 0.02
delta_std_final: 0.01
zero_policy: true           # then replaced by init_model's weights
init_model: controllers/rl/models/ars_realistic_dense
