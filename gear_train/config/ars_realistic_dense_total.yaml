# Step 2 of the realistic rig's shipped `rl` (controllers/rl/models/ars_realistic_dense): step 1
# (ars_realistic_dense.yaml, scored on the housing's mesh orders) continued with score orders+total, the mean of the
# housing's mesh-order and total cost in dB, because on the orders alone step 1 bought a quieter whine with a
# broadband rise at some speeds (gear-train's final evaluation of step 1, seed 0: the housing in total +13 dB at 1.45,
# +17 dB at 1.85):
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic_dense_total.yaml \
#     --frequencies <step 1's 22> --hyperparams init_model=<step 1 final> ...
n_timesteps: 16830000       # env steps: 30 updates of 2 n_delta + 1 rows x 22 frequencies x 1500 samples (linear decay)
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
score: orders+total       # the geometric mean of the orders cost and the total cost (gear_train.ars)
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
zero_policy: true           # then replaced by init_model's weights
init_model: controllers/rl/models/ars_realistic_dense  # the command line gives step 1's model
