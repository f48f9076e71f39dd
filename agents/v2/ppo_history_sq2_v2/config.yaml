name: ppo_history_sq2_v2
algo: ppo
mode: residual
seed: 0
env_kwargs:
  action_mode: residual
  controller: CCCANTSMC
  controller_kwargs:
    c1:
    - 17.59186358793208
    - 17.59186358793208
    c2:
    - 1.6346397278049294
    - 2.2067636325366546
    upsilon:
    - 0.5481053732797749
    - 1.8087477318232572
    xi: 3.9078839423193776
    mu: 0.3564127857873076
    kp_c: 395685.5725700946
    kd_c: 69.91920278001261
  agent_period: 5
  obs_features:
  - joint_error
  - task_error
  - contour_error
  - direction
  - preview
  - corner
  - joint_state
  - base_torque
  - sliding
  - k_hat
  - saturation
  obs_history: 4
  preview_s:
  - 0.01
  - 0.025
  - 0.05
  reward_weights:
    contour: 0.0
    joint: 0.1
    effort: 0.01
    action_rate: 0.05
    termination: 10.0
    residual: 1.0
    chattering: 10.0
    contour_sq: 2.0
  residual_fraction: 0.5
  residual_after_limit: true
  residual_deadzone: 0.1
  residual_max_nm: 75.0
  gain_bounds: {}
  torque_limit_nm: 1000.0
  max_contour_error_m: 0.1
  max_joint_error_rad: 1.0
  max_joint_speed_rad_s: 50.0
  observe: measured
base: CCCANTSMC-tuned
reward_scale: base
reward_scale_base_contour_rms_m:
  tri_nominal_v2: 0.0009468496226789331
  tri_loe_v2: 0.000972643749712687
  tri_bias_v2: 0.0009987343338246496
  tri_mismatch_v2: 0.0009747865365261308
  tri_payload_v2: 0.0009476594694955745
  tri_noise_v2: 0.0009391598460953168
  square_loe_v2: 0.0011767713673221422
  circle_bias_v2: 0.000180527994696207
q0_spread_rad: null
status: done
started: '2026-12-24T04:09:28+00:00'
timesteps_requested: 100000000
n_envs: 64
hyperparams_file: agents/hyperparams/v2/ppo_residual.yml
hyperparams_given:
  n_envs: 8
  n_timesteps: 500000.0
  policy: MlpPolicy
  learning_rate: 0.0003
  n_steps: 600
  batch_size: 2400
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
  batch_size: 2400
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
- name: tri_nominal_v2
  hash: 27447cf1771d445a
  engine: fast
- name: tri_loe_v2
  hash: 1d58cc90cff73e2a
  engine: fast
- name: tri_bias_v2
  hash: a566f31ff7fd4348
  engine: fast
- name: tri_mismatch_v2
  hash: e2eed014ff28f4ba
  engine: fast
- name: tri_payload_v2
  hash: 47cf7ee5c12ea46c
  engine: fast
- name: tri_noise_v2
  hash: 1147eca30d22fe2f
  engine: fast
- name: square_loe_v2
  hash: 3a5a318a0fb18be5
  engine: fast
- name: circle_bias_v2
  hash: d8b280330fdac91c
  engine: fast
env_scenarios:
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
- tri_nominal_v2
- tri_loe_v2
- tri_bias_v2
- tri_mismatch_v2
- tri_payload_v2
- tri_noise_v2
- square_loe_v2
- circle_bias_v2
env_weights: {}
shapes: null
validation_scenarios:
- name: paper_nofault
  hash: 013413d451430c4b
  engine: fast
- name: tri_slow_drive_v2
  hash: 3fdd0aab8331093f
  engine: fast
- name: tri_saturation_v2
  hash: 6578bfd42caf0b1e
  engine: fast
- name: tri_paperfault_v2
  hash: 3dd3517a16451825
  engine: fast
- name: square_mismatch_v2
  hash: 8a9eab56ca3748e7
  engine: fast
- name: circle_nominal_v2
  hash: 6ac0d0ace026ca94
  engine: fast
validation_seeds:
- 10000
- 10001
- 10002
validation_reference: CCCANTSMC
suite_version: 2
suite:
  version: 2
  hash: 1534b14ec2b76fb4
  file: src/contour_env/data/suite_v2.yaml
  scenario_hashes:
    paper: f2485b6ebaad264c
    paper_nofault: 013413d451430c4b
    tri_nominal_v2: 27447cf1771d445a
    tri_loe_v2: 1d58cc90cff73e2a
    tri_bias_v2: a566f31ff7fd4348
    tri_mismatch_v2: e2eed014ff28f4ba
    tri_payload_v2: 47cf7ee5c12ea46c
    tri_noise_v2: 1147eca30d22fe2f
    square_loe_v2: 3a5a318a0fb18be5
    circle_bias_v2: d8b280330fdac91c
    tri_slow_drive_v2: 3fdd0aab8331093f
    tri_saturation_v2: 6578bfd42caf0b1e
    tri_paperfault_v2: 3dd3517a16451825
    square_mismatch_v2: 8a9eab56ca3748e7
    circle_nominal_v2: 6ac0d0ace026ca94
    tri_stuck_v2: eb241056d9b5e200
    tri_limit_drop_v2: 90c503198543c1ea
    tri_dropout_v2: d806c42124f0c5e9
    tri_fast_v2: 385bd88a31d5b1d0
    ellipse_paperfault_v2: df932417154224e0
    pentagon_loe_v2: a72bf1b810be564b
    star_loe_v2: 5a94c1c308b69915
    slot_compound_v2: c5368e82f48e22b7
resumed: null
cli:
  algo: ppo
  mode: residual
  split: train
  suite: v2
  scenarios: null
  val_scenarios: null
  timesteps: 100000000
  seed: 0
  seeds:
  - 0
  n_envs: 64
  env_weights: []
  out: runs/s28
  name: ppo_history_sq2_v2
  conf_file: agents/hyperparams/v2/ppo_residual.yml
  hyperparams:
  - n_steps=600
  - batch_size=2400
  env_kwargs:
  - residual_after_limit=true
  - residual_deadzone=0.1
  - residual_max_nm=75
  - 'reward_weights={residual: 1.0, chattering: 10.0, contour: 0.0, contour_sq: 2.0}'
  - obs_history=4
  - obs_features=[joint_error, task_error, contour_error, direction, preview, corner, joint_state, base_torque,
    sliding, k_hat, saturation]
  controller: CCCANTSMC-tuned
  reward_scale: base
  residual_fraction: 0.5
  q0_spread: null
  shapes: 0
  shape_seed: 0
  shape_timing: speed
  agent_period: null
  resume: null
  eval_freq: 200000
  eval_seeds: 3
  eval_first_seed: 10000
  eval_engine: fast
  select: no-harm
  harm_tol: 0.05
  chattering_tol: 0.0
  checkpoint_freq: 50000
  engine: fast
  warmup_steps: 0
  warmup_noise: 0.1
  zero_init: auto
  init_log_std: -1.0
  torch_threads: 1
  device: cpu
  max_minutes: 27.0
  verbose: 0
  progress_bar: false
  force: false
  export: null
  export_model: best
  argv:
  - --algo
  - ppo
  - --mode
  - residual
  - --suite
  - v2
  - --conf-file
  - agents/hyperparams/v2/ppo_residual.yml
  - --controller
  - CCCANTSMC-tuned
  - --residual-fraction
  - '0.5'
  - --env-kwargs
  - residual_after_limit=true
  - residual_deadzone=0.1
  - residual_max_nm=75
  - 'reward_weights={residual: 1.0, chattering: 10.0, contour: 0.0, contour_sq: 2.0}'
  - obs_history=4
  - obs_features=[joint_error, task_error, contour_error, direction, preview, corner, joint_state, base_torque,
    sliding, k_hat, saturation]
  - --reward-scale
  - base
  - --timesteps
  - '100000000'
  - --max-minutes
  - '27'
  - --eval-freq
  - '200000'
  - --select
  - no-harm
  - --chattering-tol
  - '0'
  - --name
  - ppo_history_sq2_v2
  - --seeds
  - '0'
  - --out
  - runs/s28
  - --no-progress-bar
  - --n-envs
  - '64'
  - --hyperparams
  - n_steps=600
  - batch_size=2400
versions:
  python: 3.11.7
  numpy: 2.4.6
  torch: 2.13.0+cpu
  stable_baselines3: 2.9.2
  gymnasium: 1.4.0
  sb3_contrib: 2.9.2
  rl_zoo3: 2.9.2
  numba: 0.68.1
  contour_env: 0.1.0
git:
  commit: 8573175cfa3c33f997893bb16571ea46842ab4c3
  dirty: false
finished: '2026-12-24T04:36:31+00:00'
wall_time_s: 1622.6
num_timesteps: 10483264
train_steps: 10483264
train_time_s: 1446.2
env_steps_per_s: 7248.8
validation_time_s: 171.4
best:
  val_score: 0.08827641121007375
  timesteps: 8000000
  harm: 1.0127337953449835
  select: no-harm
  chattering: 0.8786473885398968
  chattering_tol: 0.0
final_val_score: 0.08951014970311849
notes:
- stopped at the --max-minutes limit
exported:
  from: runs/s28/ppo_history_sq2_v2_seed0
  model: best_model.zip
  timesteps: 8000000
  val_score: 0.08827641121007375
  run_name: ppo_history_sq2_v2_seed0
selection: 'best of 3 seeds on the v2 validation split among those doing no harm there (leaderboard --split
  validation part of a 50-seed board; contour RMS / CCCANTSMC, chattering / CCCANTSMC): seed 0 (10.5M steps,
  27 min; best checkpoint 8.0M by --select no-harm --chattering-tol 0; shipped) 0.1217 / 0.146, seed 1
  (10.6M, 27 min; best 3.2M) 0.1238 / 0.159, seed 2 (10.6M, 27 min; best 9.0M) 0.1258 / 0.138;
  CCCANTSMC-tuned 0.1683 / 0.166'
