name: ppo_residual_tuned
algo: ppo
mode: residual
seed: 2
env_kwargs:
  action_mode: residual
  controller: CCCANTSMC
  controller_kwargs:
    c1:
    - 37.032776583544475
    - 37.032776583544475
    c2:
    - 38.505807692866966
    - 51.9828403853704
    upsilon:
    - 13.373891707136112
    - 44.13384263354917
    xi: 194.16084303183524
    mu: 0.7188807406986868
    kp_c: 359637.76388698875
    kd_c: 9406.604976123024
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
    residual: 1.0
  residual_fraction: 0.5
  residual_after_limit: true
  residual_deadzone: 0.1
  gain_bounds: {}
  torque_limit_nm: 1000.0
  max_contour_error_m: 0.1
  max_joint_error_rad: 1.0
  max_joint_speed_rad_s: 50.0
base: CCCANTSMC-tuned
reward_scale: base
reward_scale_base_contour_rms_m:
  tri_nominal: 0.0035637623379646648
  tri_loe: 0.003563786836400934
  tri_bias: 0.0035637620266275732
  tri_mismatch: 0.0035957266072124262
  tri_payload: 0.0035721430459039146
  tri_noise: 0.003563195577446858
  tri_lag: 0.005123410037355021
  square_loe: 0.0027240724368247037
  circle_bias: 0.0020591711946928667
q0_spread_rad: 0.25
status: done
started: '2026-12-14T05:38:18+00:00'
timesteps_requested: 3000000
n_envs: 9
hyperparams_file: /work/main/agents/hyperparams/ppo_residual.yml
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
  hash: 8755c39a214e68a6
  engine: fast
- name: tri_loe
  hash: d772e44b25d53bc0
  engine: fast
- name: tri_bias
  hash: 37905e6014a3b363
  engine: fast
- name: tri_mismatch
  hash: cc197320ff144a65
  engine: fast
- name: tri_payload
  hash: 7667debbffe130b4
  engine: fast
- name: tri_noise
  hash: 051c10d4e99962bb
  engine: numpy
- name: tri_lag
  hash: 6c16e2a119142fc5
  engine: fast
- name: square_loe
  hash: '7305199323165503'
  engine: fast
- name: circle_bias
  hash: 63f0b2faef996e53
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
  mode: residual
  split: train
  scenarios: null
  val_scenarios: null
  timesteps: 3000000
  seed: 2
  seeds: null
  n_envs: null
  out: runs
  name: ppo_residual_dz
  conf_file: null
  hyperparams: []
  env_kwargs:
  - residual_after_limit=true
  - residual_deadzone=0.1
  - 'reward_weights={residual: 1.0}'
  controller: CCCANTSMC-tuned
  reward_scale: base
  residual_fraction: 0.5
  q0_spread: 0.25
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
  max_minutes: 28.0
  verbose: 0
  progress_bar: null
  force: false
  export: null
  export_model: best
  argv:
  - --algo
  - ppo
  - --mode
  - residual
  - --controller
  - CCCANTSMC-tuned
  - --residual-fraction
  - '0.5'
  - --env-kwargs
  - residual_after_limit=true
  - residual_deadzone=0.1
  - 'reward_weights={residual: 1.0}'
  - --q0-spread
  - '0.25'
  - --reward-scale
  - base
  - --timesteps
  - '3000000'
  - --max-minutes
  - '28'
  - --eval-freq
  - '50000'
  - --name
  - ppo_residual_dz
  - --seed
  - '2'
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
  commit: d4c91bfcea28fc092b2af6e866fe0d1f2966fdd6
  dirty: false
finished: '2026-12-14T06:06:24+00:00'
wall_time_s: 1685.5
num_timesteps: 1056312
train_steps: 1056312
train_time_s: 1566.5
env_steps_per_s: 674.3
validation_time_s: 114.3
best:
  val_score: 0.8262832357469841
  timesteps: 500040
final_val_score: 0.9944542155931151
notes:
- stopped at the --max-minutes limit
exported:
  from: runs/ppo_residual_dz_seed2
  model: best_model.zip
  timesteps: 500040
  val_score: 0.8262832357469841
  run_name: ppo_residual_dz_seed2
