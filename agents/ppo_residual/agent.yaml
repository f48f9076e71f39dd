format: contour-env-agent/1
name: ppo_residual
algo: ppo
env_kwargs:
  action_mode: residual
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
  - 2
  dtype: float32
  low: -1.0
  high: 1.0
weights:
  file: policy.safetensors
  sha256: cce5769abbf5d9cad5018c96254534ce28dd5c09bc5a68c9717717344cf2882d
normalize: null
converted_from:
  file: model.zip
  sha256: e6ae22e78114f0a6d46d72b5235b9f69a739cfa5d6fa72675f7ce6efc9abbbae
