# td3 on ContourTracking-v0, action_mode=gains (rl-baselines3-zoo format).
#
#   python train/train.py --algo td3 --mode gains            # the whole train split, see README "Train"
#   python -m rl_zoo3.train --algo td3 --env ContourTracking-v0 --gym-packages contour_env \
#       --conf-file agents/hyperparams/td3_gains.yml \
#       --env-kwargs action_mode:"'gains'" scenario:"'tri_nominal'"
#
# rl_zoo3 builds n_envs copies of ONE scenario from --env-kwargs (without it: "paper", a
# test-split scenario); train/train.py spreads the train split's scenarios over the n_envs envs.
# An episode is 600 agent steps (3 s at agent_period 5 ms); 9 envs run one episode of every
# train scenario per 5400 steps.
ContourTracking-v0:
  n_envs: 9
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  learning_rate: !!float 1e-3
  buffer_size: 200000
  batch_size: 256
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  learning_starts: 5400
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
  normalize: false
  env_wrapper: null
