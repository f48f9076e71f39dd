format: contour-env-agent/1
name: ppo_residual_tuned
algo: ppo
base: CCCANTSMC-tuned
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
  sha256: 7f31ea455b8e9a6fd3c323ab387b970a11f32e28be7456907c24050b8682cc40
normalize: null
converted_from:
  file: model.zip
  sha256: 0266ecbfac1829344997d85c89a65862b8761fdffe26594dbdc7256325856bd1
