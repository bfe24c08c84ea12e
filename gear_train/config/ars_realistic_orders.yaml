# ars_realistic_bands.yaml scored on the housing's mesh orders (score: orders, gear_train.ars.order_power), no
# memory, from a model given on the command line (init_model), e.g. the probe ars_realistic_notch249 (ars_realistic
# with notch-fxlms's lines in its 2.49 band, benchmarks/rl_notch_band.py):
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic_orders.yaml \
#     --frequencies 0.4 0.52 1.05 2.0 2.49 --hyperparams init_model=controllers/rl/models/ars_realistic_notch249 ...
# Every update runs 2 n_delta candidates at each training frequency and one ramp in the batched env; the fixed
# frequencies are scored on the reward sensors' (ahy1, ahy2) mesh orders 1-3 over an uncontrolled row's, the ramps
# on the total (the scenario benchmark's group score). Exploration as ars_realistic_memory.yaml's.
n_timesteps: 11520000       # env steps: 80 updates of 2 n_delta rows x (5 frequencies + 1 ramp) x 1500 samples
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
score: orders
score_orders: 3
speed_ramps: [[0.4, 2.6], [2.6, 0.4]]
ramps_per_update: 1
features:
  harmonics: 4
  error_history: 0
  action_history: 0
  action_scale: 1.0
  reward_clip: 10.0
  speed: true
  speed_bands: [0.4, 0.52, 1.05, 2.0, 2.49]
  speed_band_width: 0.05
  # N s/m: the realistic rig's velocity-feedback preset (controllers/presets.py, PRESETS["realistic"])
  velocity_gain: [[0.52, 10000.0], [1.05, 30000.0], [2.49, 3000.0]]
env_kwargs: {reward: normalised}
n_delta: 8
learning_rate: 0.02
learning_rate_final: 0.002
delta_std: 0.02
delta_std_final: 0.005
zero_policy: true           # then replaced by init_model's weights
init_model: controllers/rl/models/ars_realistic_notch249
