# rl-zoo3 hyperparameters for the driving envs, keyed by Gymnasium id. From the repo root:
#   python -m rl_zoo3.train --algo ppo --env covlm/town02-v0 --gym-packages covlm_mj --conf-file configs/rl_zoo3.yml
# Plain PPO on the default observation (waypoints + vehicle measures, a Dict: hence MultiInputPolicy), with
# the settings of configs/fast.yaml (tuned for a 2-core CPU): lr 3e-4 decaying linearly, 5 epochs of 256,
# small initial action noise, no entropy bonus, observations normalised (not rewards), the paper's MLP.
# Env options go in env_kwargs (EnvConfig fields), e.g. env_kwargs: {traffic: regular, seg_camera: front};
# with seg_camera add norm_obs_keys to normalize so the image is not normalised.
# The file ends in .yml so `covlm train --preset` (which lists configs/*.yaml) does not offer it.
covlm/town02-v0: &driving
  policy: 'MultiInputPolicy'
  n_timesteps: !!float 5e4
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 1024
  batch_size: 256
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  learning_rate: lin_3e-4
  policy_kwargs: "dict(log_std_init=-1.2, net_arch=dict(pi=[500, 300], vf=[500, 300]))"

covlm/town03-v0: *driving
covlm/carla_town02-v0: *driving
covlm/carla_town03-v0: *driving
