name: ppo_gains
algo: ppo
mode: gains
seed: 0
env_kwargs:
  action_mode: gains
  controller: CCCANTSMC
  controller_kwargs: {}
  agent_period: 5
  obs_features:
  - joint_error
  - task_error
  - contour_error
  - direction
  - preview
  - corner
  - joint_state
  preview_s:
  - 0.01
  - 0.025
  - 0.05
  reward_weights:
    contour: 1.0
    joint: 0.1
    effort: 0.01
    action_rate: 0.05
    termination: 10.0
  residual_fraction: 0.05
  gains:
  - c1
  - c2
  - upsilon
  - kp_c
  - kd_c
  torque_limit_nm: 1000.0
  max_contour_error_m: 0.1
  max_joint_error_rad: 1.0
  max_joint_speed_rad_s: 50.0
status: done
started: '2026-12-13T23:57:58+00:00'
timesteps_requested: 1200000
n_envs: 9
hyperparams_file: /work/main/agents/hyperparams/ppo_gains.yml
hyperparams_given:
  n_envs: 9
  n_timesteps: 500000.0
  policy: MlpPolicy
  learning_rate: 0.0003
  n_steps: 600
  batch_size: 300
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)
  normalize: false
  env_wrapper: null
hyperparameters:
  policy: MlpPolicy
  learning_rate: 0.0003
  n_steps: 600
  batch_size: 300
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  clip_range_vf: null
  normalize_advantage: true
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: false
  sde_sample_freq: -1
  rollout_buffer_class: null
  rollout_buffer_kwargs: null
  target_kl: null
  stats_window_size: 100
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    log_std_init: -1.0
normalize: false
normalize_kwargs: {}
zero_init: true
init_log_std: null
warmup_steps: 0
warmup_noise: null
train_scenarios:
- name: tri_nominal
  hash: 7c2b3311534f8d48
  engine: fast
- name: tri_loe
  hash: 73b0261b40e7118e
  engine: fast
- name: tri_bias
  hash: 7b9444bd7af621a8
  engine: fast
- name: tri_mismatch
  hash: e73968cb576e9d2c
  engine: fast
- name: tri_payload
  hash: a752dc374ae0012e
  engine: fast
- name: tri_noise
  hash: 59e318580aaa0c3c
  engine: numpy
- name: tri_lag
  hash: 39002dc1bd6f4d2f
  engine: fast
- name: square_loe
  hash: 934b7e1d10768b5c
  engine: fast
- name: circle_bias
  hash: c0efe44770b8c8ee
  engine: fast
env_scenarios:
- tri_nominal
- tri_loe
- tri_bias
- tri_mismatch
- tri_payload
- tri_noise
- tri_lag
- square_loe
- circle_bias
validation_scenarios:
- name: paper_nofault
  hash: 013413d451430c4b
  engine: fast
- name: tri_delay
  hash: cfadf2f39f344d3f
  engine: fast
- name: tri_saturation
  hash: 22624f4f668f550a
  engine: fast
- name: tri_paperfault
  hash: 976c3c4ca7e9c3e0
  engine: fast
- name: square_mismatch
  hash: 78f2ac6f48010949
  engine: fast
- name: circle_nominal
  hash: 6c5e2e89a8a0e5a9
  engine: fast
validation_seeds:
- 10000
- 10001
- 10002
validation_reference: CCCANTSMC
suite_version: 1
resumed: null
cli:
  algo: ppo
  mode: gains
  split: train
  scenarios: null
  val_scenarios: null
  timesteps: 1200000
  seed: 0
  seeds:
  - 0
  - 1
  - 2
  n_envs: null
  out: runs
  name: ppo_gains
  conf_file: null
  hyperparams: []
  env_kwargs: []
  controller: null
  residual_fraction: null
  agent_period: null
  resume: null
  eval_freq: 50000
  eval_seeds: 3
  eval_first_seed: 10000
  eval_engine: fast
  checkpoint_freq: 50000
  engine: fast
  warmup_steps: 0
  warmup_noise: 0.1
  zero_init: auto
  init_log_std: -1.0
  torch_threads: 1
  device: cpu
  max_minutes: 10.0
  verbose: 0
  progress_bar: null
  force: false
  export: null
  export_model: best
  argv:
  - --algo
  - ppo
  - --mode
  - gains
  - --timesteps
  - '1200000'
  - --max-minutes
  - '10'
  - --eval-freq
  - '50000'
  - --name
  - ppo_gains
  - --seeds
  - '0'
  - '1'
  - '2'
  - --out
  - runs
versions:
  python: 3.11.7
  numpy: 2.4.6
  torch: 2.13.0+cpu
  stable_baselines3: 2.9.2
  gymnasium: 1.4.0
  sb3_contrib: null
  numba: 0.68.1
  contour_env: 0.1.0
git:
  commit: b39f617e63387b8e6c7fe83ca71d717f21be7925
  dirty: false
finished: '2026-12-14T00:08:03+00:00'
wall_time_s: 605.4
num_timesteps: 450801
train_steps: 450801
train_time_s: 552.2
env_steps_per_s: 816.4
validation_time_s: 51.7
best:
  val_score: 0.8889815614995548
  timesteps: 450036
final_val_score: 0.8889815614995548
notes:
- stopped at the --max-minutes limit
exported:
  from: runs/ppo_gains_seed0
  model: best_model.zip
  timesteps: 450036
  val_score: 0.8889815614995548
  run_name: ppo_gains_seed0
