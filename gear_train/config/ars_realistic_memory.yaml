# The realistic rig's rl with memory: controllers/rl/models/ars_realistic (velocity feedback 1e4 / 3e4 / 3e3 N s/m with
# a trained harmonic feedforward in the 0.4 / 0.52 / 2.0 bands) warm-started (init_model) with a stacked history of
# the sensors and of its own actions, scored on the housing's mesh orders:
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic_memory.yaml \
#     --frequencies 0.4 0.52 1.05 2.0 2.49 ...   (controllers/rl/models/ars_realistic_memory)
# Memory: error_history 3 (the last 3 samples of ahy1, ahy2, y1, y2) and action_history 2 (its last 2 actions), so
# the linear policy adds a learned IIR feedback (order 2 in its actions, 3 in the sensors) to the feedforward; the
# new columns start at zero (gear_train.warm_start), which is the start model exactly.
# score: orders: a candidate's vibration cost at each frequency is the housing accelerometers' mesh-order 1-3 power
# over an uncontrolled row's (gear_train.ars.order_power), the benchmark's housing_acc_orders_change_db, not the
# housing total, which at 2.49 the broadband rest dominates (the start model's 2.49 band lowered the total by raising
# orders 2-3). The ramps stay scored in total (the scenario benchmark's group score).
# Every update runs 2 n_delta candidates at each training frequency and one ramp in the batched env (one row per
# candidate, the same start for all). Smaller exploration than ars_realistic_bands.yaml's: the slew-limited harmonic
# force at 2.49 (1.2e7 N/s / (2 pi 14.9 kHz) = 128 N, 0.026 of the 5 kN limit) is about one such step.
n_timesteps: 11520000       # env steps: 80 updates of 2 n_delta rows x (5 frequencies + 1 ramp) x 1500 samples
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
score: orders               # fixed frequencies: mesh orders 1..score_orders of the reward sensors (ahy1, ahy2)
score_orders: 3
speed_ramps: [[0.4, 2.6], [2.6, 0.4]]
ramps_per_update: 1         # one of the two per update, in turn
features:
  harmonics: 4              # mesh harmonics 1-4 of the references
  error_history: 3          # memory: the last 3 samples of every sensor
  action_history: 2         # and the policy's last 2 actions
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
learning_rate_final: 0.002  # linear decay over n_timesteps
delta_std: 0.02
delta_std_final: 0.005
zero_policy: true           # then replaced by init_model's weights (the new columns zero)
init_model: controllers/rl/models/ars_realistic
