# ars.yaml on the realistic rig (gear_env.rig.realistic_rig) on its own velocity-feedback preset as the base:
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic.yaml --frequencies 0.52 1.05 2.49 ...
# (step 1 of controllers/rl/models/ars_realistic; step 2: ars_realistic_bands.yaml)
# ARS (sb3-contrib) with a linear policy, as a residual on velocity feedback: the shipped `rl` controller.
# gear-train --algo ars --frequencies 0.52 1.05 2.49 --time-budget 14 ...  (gear_train/ars.py)
# Every update runs 2 n_delta candidates at each training frequency in the batched env (one row per
# candidate, the same start for all); a candidate's return is -mean_f dB of its normalised cost over
# the last score_steps samples. The policy sees the mesh-phase references times a Gaussian band in the
# tachometer's speed around each standard frequency (features.speed_bands): a linear policy holds one
# harmonic feedforward per band; away from the bands the references fade and it is velocity feedback.
# zero_policy: the untrained policy's residual is zero, i.e. it IS velocity feedback.
n_timesteps: 40320000       # env steps: 560 updates of 2 n_delta rows x 3 frequencies x 1500 samples
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
features:
  harmonics: 4              # mesh harmonics 1-4 of the references
  error_history: 0          # the feedback is the base's: the policy adds a feedforward
  action_history: 0
  action_scale: 1.0         # the residual: up to the 5 kN limit (cancelling order 1 at 1.05 needs ~0.9 of it at its peak)
  reward_clip: 10.0
  speed: true               # the tachometer's Omega
  speed_bands: [0.52, 1.05, 2.49]
  speed_band_width: 0.05
  # N s/m: the realistic rig's velocity-feedback preset (controllers/presets.py, PRESETS["realistic"]), tuned on
  # that rig: the paper rig's gains make its housing louder
  velocity_gain: [[0.52, 10000.0], [1.05, 30000.0], [2.49, 3000.0]]
env_kwargs: {reward: normalised}
n_delta: 8
learning_rate: 0.02
learning_rate_final: 0.002  # linear decay over n_timesteps: settle on the cancellation
delta_std: 0.05
delta_std_final: 0.01
zero_policy: true
