# ppo on ContourTracking-v0, action_mode=gains, suite v2 (rl-baselines3-zoo format).
#
# The v1 file (../ppo_gains.yml) with one env per v2 train scenario (8). The v2 gain-schedule
# agent (agents/v2/ppo_gains_tuned_v2) was trained with it:
#
#   python train/train.py --algo ppo --mode gains --suite v2 \
#       --conf-file agents/hyperparams/v2/ppo_gains.yml --controller CCCANTSMC-tuned \
#       --reward-scale base
#
# An episode is 600 agent steps (3 s at agent_period 5 ms); 8 envs run one episode of every
# v2 train scenario per 4800 steps.
ContourTracking-v0:
  n_envs: 8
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
