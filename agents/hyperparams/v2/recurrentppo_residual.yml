# recurrentppo (sb3-contrib's RecurrentPPO, an LSTM policy) on ContourTracking-v0,
# action_mode=residual, suite v2 (rl-baselines3-zoo format).
#
# ppo_residual.yml's settings with MlpLstmPolicy: a 64-unit LSTM (one for the actor, one for
# the critic) before the same 64-64 networks, in place of the frame stack (obs_history) of the
# history agents: the LSTM state is the policy's memory of the episode. Two envs per v2 train
# scenario (16); n_steps 600 is one episode (3 s at agent_period 5 ms), so each rollout holds
# one whole episode per env. Fewer, larger minibatches than PPO's (5 epochs of 4 minibatches
# of 2400 steps, not 10 of 16 of 300): every minibatch runs the LSTM over its sequences one
# step at a time, and with ppo_residual.yml's settings training ran at about 190 env steps/s
# (two runs side by side on the 2 cores). The exploration run of docs/results_v2.md:
#
#   python train/train.py --algo recurrentppo --mode residual --suite v2 \
#       --conf-file agents/hyperparams/v2/recurrentppo_residual.yml --controller CCCANTSMC-tuned \
#       --residual-fraction 0.5 --reward-scale base \
#       --env-kwargs residual_after_limit=true residual_deadzone=0.1 residual_max_nm=75 \
#       'reward_weights={residual: 1.0, chattering: 10.0}' \
#       'obs_features=[joint_error, task_error, contour_error, direction, preview, corner, joint_state, base_torque, sliding, k_hat, saturation]' \
#       --timesteps 5000000 --max-minutes 25 --eval-freq 100000 --select no-harm --chattering-tol 0
ContourTracking-v0:
  n_envs: 16
  n_timesteps: !!float 5e5
  policy: MlpLstmPolicy
  learning_rate: !!float 3e-4
  n_steps: 600
  batch_size: 2400
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0, lstm_hidden_size=64)"
  normalize: false
  env_wrapper: null
