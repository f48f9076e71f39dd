# sac on ContourTracking-v0, action_mode=torque (rl-baselines3-zoo format).
#
#   python train/train.py --algo sac --mode torque            # the whole train split, see README "Train"
#   python -m rl_zoo3.train --algo sac --env ContourTracking-v0 --gym-packages contour_env \
#       --conf-file agents/hyperparams/sac_torque.yml \
#       --env-kwargs action_mode:"'torque'" scenario:"'tri_nominal'"
#
# rl_zoo3 builds n_envs copies of ONE scenario from --env-kwargs (without it: "paper", a
# test-split scenario); train/train.py spreads the train split's scenarios over the n_envs envs.
# An episode is 600 agent steps (3 s at agent_period 5 ms); 9 envs run one episode of every
# train scenario per 5400 steps.
ContourTracking-v0:
  n_envs: 9
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 500000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  learning_starts: 10000
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[256, 256])"
  normalize: false
  env_wrapper: null
