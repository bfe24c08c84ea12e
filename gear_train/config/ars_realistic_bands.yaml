# ars_warm_bands.yaml on the realistic rig on its own velocity-feedback preset as the base, from the step-1 model
# (ars_realistic.yaml's; init_model given on the command line):
# gear-train --algo ars --rig realistic --config gear_train/config/ars_realistic_bands.yaml \
#     --frequencies 0.4 0.52 1.05 2.0 2.49 --hyperparams init_model=<step 1 final> ...
# Fine-tuning the shipped `rl` model (controllers/rl/models/ars_speed, ars.yaml's) with the run-up and
# run-down among the candidates' episodes (ars_ramps.yaml's episodes), from its weights (init_model:
# gear_train.warm_start), with more speed bands:
# gear-train --algo ars --config gear_train/config/ars_warm_bands.yaml --frequencies 0.4 0.52 1.05 2.0 2.49 ...
# (controllers/rl/models/ars_warm_bands). ars_warm.yaml with two more speed bands, 0.4 and 2.0 (on the ramps the
# shipped policy is velocity feedback there; a feedforward gains most), which start at zero
# (gear_train.warm_start) and are trained at their own frequencies; a larger first step than
# ars_warm.yaml's (ars.yaml's), for the new bands' weights, with less exploration than ars.yaml's (0.03 falling
# to 0.005: learning_rate 0.03 / delta_std 0.04 lost 0.49 dB at 2.49 with --seed 1). Fine-tune ~180 s: with the
# start model's 700 s the chain is ~14.7 min.
# Every update runs 2 n_delta candidates at each training frequency in the batched env (one row per
# candidate, the same start for all); a candidate's return is -mean_f dB of its normalised cost over
# the last score_steps samples. The policy sees the mesh-phase references times a Gaussian band in the
# tachometer's speed around each standard frequency (features.speed_bands): a linear policy holds one
# harmonic feedforward per band; away from the bands the references fade and it is velocity feedback.
# zero_policy: the untrained policy's residual is zero, i.e. it IS velocity feedback.
n_timesteps: 12240000       # env steps: 85 updates of 2 n_delta rows x (5 frequencies + 1 ramp) x 1500 samples
policy: LinearPolicy
max_episode_steps: 1500     # samples per candidate episode
score_steps: 750            # the last 750 are scored (the transient of switching the candidate on is not)
# the run-up and run-down of the scenario benchmark, each in one 1500-sample episode (gear_train.ars.ramp_schedule),
# the speed read live; each scored like a frequency, by its segments' dB against an uncontrolled row
speed_ramps: [[0.4, 2.6], [2.6, 0.4]]
ramps_per_update: 1         # one of the two per update, in turn (the updates of ars.yaml in about its time)
features:
  harmonics: 4              # mesh harmonics 1-4 of the references
  error_history: 0          # the feedback is the base's: the policy adds a feedforward
  action_history: 0
  action_scale: 1.0         # the residual: up to the 5 kN limit (cancelling order 1 at 1.05 needs ~0.9 of it at its peak)
  reward_clip: 10.0
  speed: true               # the tachometer's Omega
  speed_bands: [0.4, 0.52, 1.05, 2.0, 2.49]
  speed_band_width: 0.05
  # N s/m: the realistic rig's velocity-feedback preset (controllers/presets.py, PRESETS["realistic"]), tuned on
  # that rig: the paper rig's gains make its housing louder
  velocity_gain: [[0.52, 10000.0], [1.05, 30000.0], [2.49, 3000.0]]
env_kwargs: {reward: normalised}
n_delta: 8
learning_rate: 0.02
learning_rate_final: 0.001  # linear decay over n_timesteps
delta_std: 0.03
delta_std_final: 0.005
zero_policy: true           # then replaced by init_model's weights
init_model: controllers/rl/models/ars_speed  # a paper-rig model: give the step-1 model, --hyperparams init_model=...
