# Step 4 of the realistic rig's `rl`: the shipped ars_realistic_lines trained on the speed passing through each
# band speed at the realistic run-down's and run-up's rate (2.2 Omega in 0.5 s, gear_bench.scenarios.catalog), with
# the drive's inertia torque on the load (gear_train.ars.passing_schedule), beside the constant-speed episodes.
# A run-down lowers the transmitted torque and so the whine at every speed; a feedforward learned at constant speed
# then mis-cancels it, and the tracked lines' feedback has to make up the difference.
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic_rates.yaml \
#     --frequencies <the 22 band speeds> ...
n_timesteps: 67000000       # env steps: about 40 updates of 2 n_delta + 1 rows x 22 x 3 tasks x 1500 samples
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
score: orders+total         # the geometric mean of the orders cost and the total cost (gear_train.ars)
score_orders: 3
credit: bands
speed_rates: [-4.4, 4.4]    # Omega per second: the realistic run-down and run-up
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
  line_scale: 0.03
env_kwargs: {reward: normalised}
n_delta: 8
learning_rate: 0.01
learning_rate_final: 0.005  # linear decay over n_timesteps
delta_std: 0.015
delta_std_final: 0.01
zero_policy: true           # then replaced by init_model's weights
init_model: controllers/rl/models/ars_realistic_lines
