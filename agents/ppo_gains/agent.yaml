format: contour-env-agent/1
name: ppo_gains
algo: ppo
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
  - 24
  dtype: float32
  low: -10.0
  high: 10.0
action_space:
  type: Box
  shape:
  - 5
  dtype: float32
  low: -1.0
  high: 1.0
weights:
  file: policy.safetensors
  sha256: 5d98229a05268dd84015e2e81699504ced235c1df71c1e49423b67950266e57a
normalize: null
converted_from:
  file: model.zip
  sha256: 108bace7aafde37c07d9e8f3c2b0996867220d3b4a7cf067b040647cac9dc83a
