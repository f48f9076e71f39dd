format: contour-env-agent/1
name: ppo_history_sq2g_v2
algo: ppo
base: CCCANTSMC-tuned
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
policy:
  class: ActorCriticPolicy
  kwargs:
    normalize_images: true
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    activation_fn: Tanh
    use_sde: false
    log_std_init: -1.0
    ortho_init: true
    features_extractor_class: FlattenExtractor
    share_features_extractor: true
observation_space:
  type: Box
  shape:
  - 128
  dtype: float32
  low: -10.0
  high: 10.0
action_space:
  type: Box
  shape:
  - 2
  dtype: float32
  low: -1.0
  high: 1.0
weights:
  file: policy.safetensors
  sha256: 4087ba7a7722a550b5cd1ab5e5efb7e85fdb29029ad2090348fae12b83e248a5
normalize: null
converted_from:
  file: model.zip
  sha256: e7791fe06ea5d045f3fc7f0cebcb0e9d24b7611600c3d11bfcdb68e8e5d85af3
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
