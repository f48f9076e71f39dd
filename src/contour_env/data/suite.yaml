# The contour-env scenario suite. Fixed before any agent is trained on it: a change to any
# scenario below, or to the defaults, must bump `version` (the leaderboard records it and the
# hash of every resolved scenario).
#
# Magnitudes are those that small geared electric arms see (a 0.2 m / 0.15 m two-link arm with
# harmonic or planetary drives, joint inertia ~1-3 kg m^2 including the reflected rotor):
# - model mismatch: identified masses and inertias are typically within 10-20 % of the truth;
# - payload: up to 0.5 kg at the tip, a third of link 2's mass (a small tool or part);
# - friction: geared joints show 0.1-1 N m s/rad viscous and 0.1-0.5 N m Coulomb friction;
# - disturbance: a few N m (cable drag, contact, vibration of the base), below ~2 Hz;
# - encoders: 17-19 bit absolute encoders give 1e-5 to 5e-5 rad steps; noise of the
#   differentiated velocity 1e-3 to 1e-2 rad/s;
# - delay: 1-3 ms of bus and computation delay at a 1 kHz loop (EtherCAT / CAN);
# - actuator lag: current-loop bandwidths of 50-300 Hz, i.e. 0.5-3 ms time constants;
# - saturation: drives of such arms peak at 50-150 N m after the gearbox;
# - faults: losses of effectiveness of 20-60 %, bias torques of 5-20 N m (a failing current
#   sensor), a joint whose drive freezes, a drive whose limit halves (thermal derating),
#   intermittent dropouts of 10-30 % duty (a loose connector); onsets between 0.8 and 2.2 s.
#
# Splits: `train` is all an agent may be trained on, `validation` is for model selection and
# tuning, `test` is scored only. The test split holds contours (an ellipse, a pentagon, the
# faster triangle) and fault classes (the paper's fault, stuck joint, torque-limit drop,
# dropout) that the train split does not.
#
# Each scenario is a Scenario.from_dict mapping; `defaults` is merged in first (mappings merged
# key by key, everything else replaced) unless the scenario says `inherit_defaults: false`.
# World specs name their class in `type` (see contour_env.world).

version: 1

# `q0: reference` starts the arm on the reference's first point by inverse kinematics, in
# numpy (arccos). Its last bit depends on the CPU: numpy's AVX-512 arccos gives
# 0.8956647938578649 rad for the triangle's start, the C library's (AVX2 machines) the
# correctly rounded 0.895664793857865. The suite was frozen on an AVX-512 machine, so the
# triangles write that start out (`q0: *tri_q0`): the same scenarios, and the same hashes,
# on every machine.
defaults:
  q0: reference
  q0_spread_rad: 0.02
  uncertainty:
    mass_scale: [0.9, 1.1]
    inertia_scale: [0.9, 1.1]
  world:
    friction: {viscous_nm_s: [0.2, 0.8], coulomb_nm: [0.1, 0.5]}
    disturbances:
      - {type: SinusoidDisturbanceSpec, amplitude_nm: [0.5, 3.0], frequency_hz: [0.3, 2.0],
         phase_rad: [0.0, 6.283185]}
    faults: []
  actuator: {torque_limit_nm: 1000.0}

scenarios:
  # ------------------------------------------------------------------ the paper
  paper:
    split: test
    inherit_defaults: false
    description: the paper's experiment exactly (q0 = [0.3, 0.3], fault on joint 1 from 1.5 s)
    contour: {type: paper_triangle}
    uncertainty: {mass_scale: 1.1, inertia_scale: 1.1}
    world:
      friction: {viscous_nm_s: 0.5, coulomb_nm: 0.3}
      disturbances: [{type: SinusoidDisturbanceSpec, amplitude_nm: 2.0, frequency_hz: 1.0}]
      faults: [{type: PaperFaultSpec}]
    actuator: {torque_limit_nm: 1000.0}
    q0: [0.3, 0.3]
  paper_nofault:
    split: validation
    inherit_defaults: false
    description: the paper's experiment without the fault
    contour: {type: paper_triangle}
    uncertainty: {mass_scale: 1.1, inertia_scale: 1.1}
    world:
      friction: {viscous_nm_s: 0.5, coulomb_nm: 0.3}
      disturbances: [{type: SinusoidDisturbanceSpec, amplitude_nm: 2.0, frequency_hz: 1.0}]
      faults: []
    actuator: {torque_limit_nm: 1000.0}
    q0: [0.3, 0.3]

  # ------------------------------------------------------------------ train
  tri_nominal:
    split: train
    description: triangle from the reference, mismatch, friction, disturbance
    contour: {type: paper_triangle}
    # The start the frozen hash was made with (see the note at `defaults`).
    q0: &tri_q0 [-0.057562921169951764, 0.8956647938578649]
  tri_loe:
    split: train
    description: triangle, loss of effectiveness 20-60 % on both joints
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], onset_s: [0.8, 2.2]}]
  tri_bias:
    split: train
    description: triangle, bias torque 5-20 N m on joint 2
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: BiasTorqueSpec, bias_nm: [5.0, 20.0], joints: [false, true],
                onset_s: [0.8, 2.2]}]
  tri_mismatch:
    split: train
    description: triangle, masses and inertias 20 % off, centres of mass 10 % off
    contour: {type: paper_triangle}
    q0: *tri_q0
    uncertainty: {mass_scale: [0.8, 1.2], inertia_scale: [0.8, 1.2], com_scale: [0.9, 1.1]}
  tri_payload:
    split: train
    description: triangle, payload 0-0.5 kg at the tip
    contour: {type: paper_triangle}
    q0: *tri_q0
    uncertainty: {mass_scale: [0.9, 1.1], inertia_scale: [0.9, 1.1], payload_kg: [0.0, 0.5]}
  tri_noise:
    split: train
    description: triangle, encoder noise and quantisation, velocity noise
    contour: {type: paper_triangle}
    q0: *tri_q0
    sensor: {q_noise_std_rad: [1.0e-5, 5.0e-5], dq_noise_std_rad_s: [1.0e-3, 1.0e-2],
             q_quantum_rad: 1.2e-5}
  tri_lag:
    split: train
    description: triangle, first-order actuator lag 0.5-3 ms
    contour: {type: paper_triangle}
    q0: *tri_q0
    actuator: {torque_limit_nm: 1000.0, time_constant_s: [0.0005, 0.003]}
  square_loe:
    split: train
    description: square, loss of effectiveness on joint 1
    contour: {type: polyline, vertices: [[0.25, 0.05], [0.25, 0.2], [0.1, 0.2], [0.1, 0.05]],
              durations: 0.75, closed: true}
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], joints: [true, false],
                onset_s: [0.8, 2.2]}]
  circle_bias:
    split: train
    description: circle of 6 cm, bias torque on joint 1
    contour: {type: circle, center: [0.2, 0.12], radius: 0.06, period_s: 3.0}
    world:
      faults: [{type: BiasTorqueSpec, bias_nm: [5.0, 20.0], joints: [true, false],
                onset_s: [0.8, 2.2]}]

  # ------------------------------------------------------------------ validation
  tri_delay:
    split: validation
    description: triangle, measurement delay 1-3 ms
    contour: {type: paper_triangle}
    q0: *tri_q0
    sensor: {delay_ticks: [1, 3]}
  tri_saturation:
    split: validation
    description: triangle, drives saturating at 60-150 N m
    contour: {type: paper_triangle}
    q0: *tri_q0
    actuator: {torque_limit_nm: [60.0, 150.0]}
  tri_paperfault:
    split: validation
    description: triangle from the reference, the paper's fault with random onset and size
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: PaperFaultSpec, onset_s: [0.8, 2.2], scale: [0.5, 1.0]}]
  square_mismatch:
    split: validation
    description: square, masses and inertias 20 % off
    contour: {type: polyline, vertices: [[0.25, 0.05], [0.25, 0.2], [0.1, 0.2], [0.1, 0.05]],
              durations: 0.75, closed: true}
    uncertainty: {mass_scale: [0.8, 1.2], inertia_scale: [0.8, 1.2]}
  circle_nominal:
    split: validation
    description: circle of 6 cm, mismatch, friction, disturbance
    contour: {type: circle, center: [0.2, 0.12], radius: 0.06, period_s: 3.0}

  # ------------------------------------------------------------------ test
  tri_stuck:
    split: test
    description: triangle, joint 2's drive freezes at its torque
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: StuckJointSpec, joints: [false, true], onset_s: [0.8, 2.2],
                sigma_per_s: 50.0}]
  tri_limit_drop:
    split: test
    description: triangle, drive limits drop to 40-60 % of 150 N m
    contour: {type: paper_triangle}
    q0: *tri_q0
    actuator: {torque_limit_nm: 150.0}
    world:
      faults: [{type: TorqueLimitDropSpec, limit_nm: 150.0, fraction: [0.4, 0.6],
                onset_s: [0.8, 2.2]}]
  tri_dropout:
    split: test
    description: triangle, intermittent dropouts of both drives (10-30 % duty)
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: DropoutSpec, period_s: [0.1, 0.3], duty: [0.1, 0.3], onset_s: [0.8, 2.2],
                sigma_per_s: 1000.0}]
  tri_fast:
    split: test
    description: the triangle at 1.5 times the feed rate (2 s), the paper's fault
    contour: {type: paper_triangle, time_scale: 0.6666667}
    q0: *tri_q0
    world:
      faults: [{type: PaperFaultSpec, onset_s: [0.6, 1.4], scale: [0.5, 1.0]}]
  ellipse_paperfault:
    split: test
    description: an ellipse (Lissajous 1:1), the paper's fault
    contour: {type: lissajous, center: [0.2, 0.15], amplitude: [0.08, 0.05],
              freq: [0.3333333333333333, 0.3333333333333333], duration_s: 3.0}
    world:
      faults: [{type: PaperFaultSpec, onset_s: [0.8, 2.2], scale: [0.5, 1.0]}]
  pentagon_loe:
    split: test
    description: a regular pentagon of circumradius 7 cm, loss of effectiveness
    contour: {type: polyline, vertices: [[0.27, 0.15], [0.2216, 0.2166], [0.1434, 0.1912],
                                         [0.1434, 0.1088], [0.2216, 0.0834]],
              durations: 0.6, closed: true}
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], onset_s: [0.8, 2.2]}]
