# ppo on ContourTracking-v0, action_mode=residual, suite v2 (rl-baselines3-zoo format).
#
# The v1 file (../ppo_residual.yml) with one env per v2 train scenario (8). The v2 agents
# (agents/v2/ppo_residual_tuned_v2, ppo_history_tuned_v2, ppo_history_long_v2) were trained
# with it:
#
#   python train/train.py --algo ppo --mode residual --suite v2 \
#       --conf-file agents/hyperparams/v2/ppo_residual.yml --controller CCCANTSMC-tuned \
#       --residual-fraction 0.5 --reward-scale base \
#       --env-kwargs residual_after_limit=true residual_deadzone=0.1 'reward_weights={residual: 1.0}'
#
# (the history variants add obs_history=4 and the controller's internals to --env-kwargs;
# ppo_history_long_v2 also --timesteps 5000000 --max-minutes 20 --select no-harm, see
# docs/results_v2.md). An episode is 600 agent steps
# (3 s at agent_period 5 ms); 8 envs run one episode of every v2 train scenario per 4800 steps.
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
