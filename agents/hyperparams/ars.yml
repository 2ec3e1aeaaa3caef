# ARS (augmented random search, V2-t) of a gain-scheduled linear policy: hsv_gym's own
# learner (hsv_gym_agents.ars), trained with `hsv-gym train --algo ars`. Key names follow
# RL Zoo's ARS entries where they mean the same (n_delta, n_top, learning_rate,
# delta_std, n_eval_episodes), but the policy is not sb3-contrib's LinearPolicy, so
# RL Zoo cannot train this file.
#
# One iteration plays 2 * n_delta candidates on the same n_eval_episodes scenarios of
# train_v1 (common random numbers) in one native vector env of
# 2 * n_delta * n_eval_episodes + n_eval_episodes members: (2 * 32 + 1) * 4 * 200 =
# 52,000 env steps. delta_std is the exploration in gain units of the normalised observation;
# schedule: the observation blocks whose entries make the gains vary with the flight
# (order 1: affine in the flight condition and temperatures).
hsv_gym/SurfacePitch-v3: &defaults
  n_timesteps: !!float 1e7
  policy: 'ScheduledLinearPolicy'
  policy_kwargs: "dict(schedule=['flight', 'thermal'], schedule_order=1, obs_clip=5.0, residual_scale=1.0)"
  n_delta: 32
  n_top: 16
  learning_rate: 0.02
  delta_std: 0.01
  n_eval_episodes: 4

hsv_gym/CoupledPitch-v3:
  <<: *defaults
