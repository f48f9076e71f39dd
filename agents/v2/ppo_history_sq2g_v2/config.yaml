name: ppo_history_sq2g_v2
algo: ppo
mode: residual
seed: 3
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
started: '2026-12-24T06:24:43+00:00'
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
validation_guard:
  count: 16
  seed: 1
  seeds:
  - 10000
  - 10001
  - 10002
  scenarios:
  - name: tri_nominal_v2_guard0
    description: tri_nominal_v2's world on guard contour 0 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.22293
        - 0.19888
      - - 0.16867
        - 0.20767
      - - 0.08464
        - 0.15421
      - - 0.123
        - 0.10554
      - - 0.17176
        - 0.02032
      - - 0.23366
        - 0.04034
      - - 0.26589
        - 0.10615
      - - 0.27599
        - 0.1663
      - - 0.22293
        - 0.19888
      speed: 0.23052258208947257
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.26231914712534055
    - 1.1086719521261374
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_loe_v2_guard1
    description: tri_loe_v2's world on guard contour 1 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.14725
        - 0.04421
      - - 0.2136
        - 0.08014
      - - 0.24529
        - 0.19244
      - - 0.21375
        - 0.22011
      - - 0.12544
        - 0.22549
      - - 0.05097
        - 0.14602
      - - 0.09706
        - 0.11707
      - - 0.14725
        - 0.04421
      speed: 0.23540224766842124
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: LossOfEffectivenessSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - true
        - true
        rho:
        - 0.2
        - 0.6
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.5463616155878936
    - 2.275378069577555
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_bias_v2_guard2
    description: tri_bias_v2's world on guard contour 2 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.08204
        - 0.02941
      - - 0.1739
        - 0.02366
      - - 0.25351
        - 0.05595
      - - 0.26091
        - 0.13184
      - - 0.19417
        - 0.22061
      - - 0.14171
        - 0.18977
      - - 0.09188
        - 0.15788
      - - 0.08204
        - 0.02941
      speed: 0.25376846856301477
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: BiasTorqueSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - false
        - true
        bias_nm:
        - 5.0
        - 20.0
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.42296040575028737
    - 2.726489780685528
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_mismatch_v2_guard3
    description: tri_mismatch_v2's world on guard contour 3 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.22057
        - 0.21626
      - - 0.15795
        - 0.22419
      - - 0.1067
        - 0.20211
      - - 0.08521
        - 0.16633
      - - 0.11539
        - 0.08759
      - - 0.20034
        - 0.083
      - - 0.25659
        - 0.11072
      - - 0.22057
        - 0.21626
      speed: 0.22512861129488412
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.8
      - 1.2
      inertia_scale:
      - 0.8
      - 1.2
      com_scale:
      - 0.9
      - 1.1
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.3574825827986423
    - 0.9900374611922722
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_payload_v2_guard4
    description: tri_payload_v2's world on guard contour 4 (seed 1)
    contour:
      type: lissajous
      center:
      - 0.15618
      - 0.1093
      amplitude:
      - 0.04689
      - 0.03661
      freq:
      - 0.28901734104046245
      - 0.28901734104046245
      phase:
      - -1.5707963267948966
      - 0.0
      duration_s: 3.46
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg:
      - 0.0
      - 0.5
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.0518628270731365
    - 2.2698410599105054
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_noise_v2_guard5
    description: tri_noise_v2's world on guard contour 5 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.24127
        - 0.10859
      - - 0.1128
        - 0.05744
      - - 0.17182
        - 0.26626
      - - 0.24127
        - 0.10859
      speed: 0.21710555304020998
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad:
      - 1.0e-05
      - 5.0e-05
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.17446982248372978
    - 1.4454180834052281
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: square_loe_v2_guard6
    description: square_loe_v2's world on guard contour 6 (seed 1)
    contour:
      type: lissajous
      center:
      - 0.15027
      - 0.13658
      amplitude:
      - 0.03233
      - 0.03342
      freq:
      - 0.390625
      - 0.390625
      phase:
      - -1.5707963267948966
      - 0.0
      duration_s: 2.56
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: LossOfEffectivenessSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - true
        - false
        rho:
        - 0.2
        - 0.6
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.0541540596721517
    - 2.0931650130092843
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: circle_bias_v2_guard7
    description: circle_bias_v2's world on guard contour 7 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.26784
        - 0.06545
      - - 0.25357
        - 0.20164
      - - 0.067
        - 0.11998
      - - 0.26784
        - 0.06545
      speed: 0.21602559033099528
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: BiasTorqueSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - true
        - false
        bias_nm:
        - 5.0
        - 20.0
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.31897383988038586
    - 1.3434775040898108
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_nominal_v2_guard8
    description: tri_nominal_v2's world on guard contour 8 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.1999
        - 0.06996
      - - 0.28256
        - 0.19923
      - - 0.18503
        - 0.23548
      - - 0.0992
        - 0.14846
      - - 0.1999
        - 0.06996
      speed: 0.2393377136734483
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.4069340600125235
    - 1.8693028868924448
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_loe_v2_guard9
    description: tri_loe_v2's world on guard contour 9 (seed 1)
    contour:
      type: lissajous
      center:
      - 0.15517
      - 0.18276
      amplitude:
      - 0.06322
      - 0.03803
      freq:
      - 0.3021148036253776
      - 0.3021148036253776
      phase:
      - -1.5707963267948966
      - 0.0
      duration_s: 3.31
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: LossOfEffectivenessSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - true
        - true
        rho:
        - 0.2
        - 0.6
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.34535024082381494
    - 1.9220405506430105
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_bias_v2_guard10
    description: tri_bias_v2's world on guard contour 10 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.18826
        - 0.24031
      - - 0.2658
        - 0.21054
      - - 0.3012
        - 0.16548
      - - 0.25726
        - 0.09382
      - - 0.20222
        - 0.06429
      - - 0.12005
        - 0.12556
      - - 0.06716
        - 0.18501
      - - 0.12014
        - 0.25643
      - - 0.18826
        - 0.24031
      speed: 0.23783244458687755
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: BiasTorqueSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - false
        - true
        bias_nm:
        - 5.0
        - 20.0
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.4703649711314508
    - 1.0338527638430497
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_mismatch_v2_guard11
    description: tri_mismatch_v2's world on guard contour 11 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.27758
        - 0.13705
      - - 0.2379
        - 0.20691
      - - 0.12225
        - 0.21073
      - - 0.10984
        - 0.14192
      - - 0.13255
        - 0.06416
      - - 0.17271
        - 0.05901
      - - 0.26218
        - 0.09015
      - - 0.27758
        - 0.13705
      speed: 0.24272644296359888
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.8
      - 1.2
      inertia_scale:
      - 0.8
      - 1.2
      com_scale:
      - 0.9
      - 1.1
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.04395026171974248
    - 0.9817648441051038
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_payload_v2_guard12
    description: tri_payload_v2's world on guard contour 12 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.10561
        - 0.2089
      - - 0.22071
        - 0.2237
      - - 0.27564
        - 0.17552
      - - 0.25156
        - 0.07176
      - - 0.17084
        - 0.08355
      - - 0.11979
        - 0.09515
      - - 0.10561
        - 0.2089
      speed: 0.26807351623189885
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg:
      - 0.0
      - 0.5
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.41405761873351166
    - 1.6996075427446942
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: tri_noise_v2_guard13
    description: tri_noise_v2's world on guard contour 13 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.17918
        - 0.04719
      - - 0.08999
        - 0.16234
      - - 0.15887
        - 0.23193
      - - 0.25733
        - 0.19301
      - - 0.2679
        - 0.13586
      - - 0.17918
        - 0.04719
      speed: 0.20189093708254072
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults: []
    sensor:
      type: SensorSpec
      q_noise_std_rad:
      - 1.0e-05
      - 5.0e-05
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.5388020189843115
    - 2.0594760163291297
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: square_loe_v2_guard14
    description: square_loe_v2's world on guard contour 14 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.28201
        - 0.04547
      - - 0.24765
        - 0.24053
      - - 0.1353
        - 0.20718
      - - 0.28201
        - 0.04547
      speed: 0.20212201894448317
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: LossOfEffectivenessSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - true
        - false
        rho:
        - 0.2
        - 0.6
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - -0.3612069817889383
    - 1.2468753989248025
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
  - name: circle_bias_v2_guard15
    description: circle_bias_v2's world on guard contour 15 (seed 1)
    contour:
      type: polyline
      vertices:
      - - 0.17796
        - 0.2111
      - - 0.24116
        - 0.13529
      - - 0.21634
        - 0.07738
      - - 0.11535
        - 0.04667
      - - 0.05632
        - 0.12306
      - - 0.12309
        - 0.20909
      - - 0.17796
        - 0.2111
      speed: 0.26918724601029487
      closed: true
    params:
      m1: 2.0
      m2: 1.5
      L1: 0.2
      L2: 0.15
      r1: 0.1
      r2: 0.075
      I1: 2.0
      I2: 0.8
      g: 9.81
    uncertainty:
      type: UncertaintySpec
      mass_scale:
      - 0.9
      - 1.1
      inertia_scale:
      - 0.9
      - 1.1
      com_scale: 1.0
      payload_kg: 0.0
    world:
      type: WorldSpec
      friction:
        type: FrictionSpec
        viscous_nm_s:
        - 0.2
        - 0.8
        coulomb_nm:
        - 0.1
        - 0.5
        v_eps_rad_s: 0.05
      disturbances:
      - type: SinusoidDisturbanceSpec
        amplitude_nm:
        - 0.5
        - 3.0
        frequency_hz:
        - 0.3
        - 2.0
        phase_rad:
        - 0.0
        - 6.283185
      faults:
      - type: BiasTorqueSpec
        onset_s:
        - 0.8
        - 2.2
        sigma_per_s: 10.0
        joints:
        - true
        - false
        bias_nm:
        - 5.0
        - 20.0
    sensor:
      type: SensorSpec
      q_noise_std_rad: 0.0
      dq_noise_std_rad_s: 0.0
      q_quantum_rad: 0.0
      delay_ticks:
      - 1
      - 2
      noise_chunk: 256
      encoder_bits:
      - 17
      - 19
      velocity_cutoff_hz:
      - 150.0
      - 400.0
    actuator:
      type: ActuatorSpec
      torque_limit_nm:
      - 50.0
      - 150.0
      time_constant_s:
      - 0.0005
      - 0.002
    q0:
    - 0.3131237648523295
    - 1.3398664033913708
    dq0:
    - 0.0
    - 0.0
    q0_spread_rad: 0.02
    dt: 0.001
    substeps: 1
    duration_s: null
    elbow: 1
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
  - 3
  n_envs: 64
  env_weights: []
  out: runs/s29
  name: ppo_history_sq2g_v2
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
  eval_freq: 400000
  eval_seeds: 3
  eval_first_seed: 10000
  eval_engine: fast
  select: no-harm
  harm_tol: 0.05
  chattering_tol: 0.0
  guard_shapes: 16
  guard_shape_seed: 1
  guard_seeds: 3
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
  - '400000'
  - --select
  - no-harm
  - --chattering-tol
  - '0'
  - --name
  - ppo_history_sq2g_v2
  - --seeds
  - '3'
  - --out
  - runs/s29
  - --no-progress-bar
  - --n-envs
  - '64'
  - --hyperparams
  - n_steps=600
  - batch_size=2400
  - --guard-shapes
  - '16'
  - --guard-seeds
  - '3'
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
  commit: f288adbe742eb71a9feb092ce2a5eda02a08c96d
  dirty: true
finished: '2026-12-24T06:51:53+00:00'
wall_time_s: 1630.4
num_timesteps: 11712064
train_steps: 11712064
train_time_s: 1348.3
env_steps_per_s: 8686.5
validation_time_s: 278.7
best:
  val_score: 0.0914491159396267
  timesteps: 3200000
  harm: 1.0286020896989099
  select: no-harm
  chattering: 0.9625410903354393
  chattering_tol: 0.0
final_val_score: 0.09492507602382484
notes:
- stopped at the --max-minutes limit
exported:
  from: runs/s29/ppo_history_sq2g_v2_seed3
  model: revalidated_model.zip
  timesteps: 4048704
  val_score: 0.1267472400615684
  run_name: ppo_history_sq2g_v2_seed3
  revalidation:
    checkpoint: checkpoints/model_4048704_steps.zip
    seeds: 30
    first_seed: 20000
    command: python -m contour_env.learn.revalidate runs/s29/ppo_history_sq2g_v2_seed3 --every 4 --guard-shapes
      16 --write-model
    guard:
      shapes: 16
      shape_seed: 1
      seeds: 10
      worst: 1.049604590232188
      worst_scenario: tri_loe_v2_guard9
selection: 'best of 3 seeds on the v2 validation split among those doing no harm there (leaderboard --split
  validation part of a 50-seed board; contour RMS / CCCANTSMC, chattering / CCCANTSMC), each seed''s
  checkpoint chosen first by python -m contour_env.learn.revalidate RUN --every 4 --guard-shapes 16
  (30 validation seeds from 20000, 16 generated guard contours x 10 seeds, the run''s --select no-harm
  --chattering-tol 0): seed 3 (11.7M steps, 27 min; revalidated checkpoint 4.05M; shipped) 0.1215 / 0.155,
  seed 4 (11.6M, 27 min; 3.85M) 0.1252 / 0.158, seed 5 (11.6M, 27 min; 4.05M) 0.1318 / 0.153;
  CCCANTSMC-tuned 0.1683 / 0.166'
