# ppo on ContourTracking-v0, action_mode=residual (rl-baselines3-zoo format).
#
#   python train/train.py --algo ppo --mode residual            # the whole train split, see README "Train"
#   python -m rl_zoo3.train --algo ppo --env ContourTracking-v0 --gym-packages contour_env \
#       --conf-file agents/hyperparams/ppo_residual.yml \
#       --env-kwargs action_mode:"'residual'" scenario:"'tri_nominal'"
#
# rl_zoo3 builds n_envs copies of ONE scenario from --env-kwargs (without it: "paper", a
# test-split scenario); train/train.py spreads the train split's scenarios over the n_envs envs.
# An episode is 600 agent steps (3 s at agent_period 5 ms); 9 envs run one episode of every
# train scenario per 5400 steps.
ContourTracking-v0:
  n_envs: 9
  n_timesteps: !!float 5e5
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  n_steps: 600
  batch_size: 300
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
  normalize: false
  env_wrapper: null
