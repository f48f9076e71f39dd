# The contour-env scenario suite, version 2: every scenario (but the paper's exact experiment)
# runs on a realistic drive chain. Frozen before any agent was trained or tuned on it: a change
# to any scenario below, to the defaults, to a split or to a deterministic flag must bump
# `version` and `frozen_hash` (tests/test_suite_v2.py recomputes the hash; the leaderboard
# records it and the hash of every resolved scenario). The seed counts are the scoring
# protocol, outside the frozen hash: they are set by the interval rule below, which needs the
# v2 tuned baselines, which need the frozen scenarios. Version 1 (suite.yaml) stays as it was and loadable
# (`--suite v1`); v2's names end in `_v2`, so a name means one scenario in either version.
#
# Why a v2. In v1 most scenarios give the drives 1000 N m, ideal sensing and no drive dynamics;
# a high-gain sliding-mode law is then close to unbeatable, and the regimes where a fixed law
# must trade accuracy against effort (saturation, drive lag, sensing delay, quantisation) each
# appear in one scenario only (issue 14). In v2 they are in every scenario, each magnitude drawn
# per episode from the episode's seed (uniform in [lo, hi], integers inclusive; see
# contour_env.model.world), for a 0.2 m / 0.15 m two-link arm with harmonic or planetary drives
# at a 1 kHz control loop:
# - saturation: drives of such arms peak at 50-150 N m after the gearbox (a 100-400 W motor,
#   0.3-1.3 N m peak, through a 1:100-1:160 reduction): torque_limit_nm [50, 150] per joint;
# - drive (current-loop) lag: a current loop of 80-320 Hz bandwidth, i.e. a first-order time
#   constant of 0.5-2 ms between the torque command and the joint torque: time_constant_s
#   [0.0005, 0.002] per joint (exact discretisation y += (1 - exp(-dt/T)) (u - y));
# - sensing delay: 1-2 ticks of bus and computation delay at 1 kHz (an EtherCAT or CAN frame
#   plus the drive's sampling): delay_ticks [1, 2];
# - encoders: 17-19 bit absolute joint encoders, i.e. a grid of 2 pi / 2**b = 4.8e-5 to
#   1.2e-5 rad: encoder_bits [17, 19] (one draw per episode, the same encoder on both joints);
# - velocity: as a real drive does, the velocity that the controllers AND the agent see is
#   computed from the quantised (and delayed) angle: the backward finite difference
#   (qm_k - qm_{k-1}) / dt, low-pass filtered by a first-order filter at f_c, discretised
#   exactly for an input held over the tick: v += (1 - exp(-2 pi f_c dt)) (raw - v)
#   (SensorSpec.velocity_cutoff_hz). Servo drives set this filter a few times above their
#   velocity-loop bandwidth (50-150 Hz for such arms): velocity_cutoff_hz [150, 400] per joint,
#   a lag of 1 / (2 pi f_c) = 0.4-1.1 ms on top of the half tick of the difference. At 17 bits
#   the raw difference alone jumps by 0.048 rad/s per encoder count; after the filter the
#   velocity noise at rest-to-slow motion is ~1e-3 to 1e-2 rad/s, the range v1 used as
#   Gaussian noise on dq (which is not how a drive's velocity errs: it lags and it is
#   correlated with the angle's quantisation).
# The world otherwise keeps v1's magnitudes (suite.yaml): mismatch within 10 % (20 % where
# named), friction 0.2-0.8 N m s/rad + 0.1-0.5 N m, disturbances 0.5-3 N m below 2 Hz, payload
# up to 0.5 kg, faults of v1's classes and sizes with onsets between 0.8 and 2.2 s.
#
# Splits (v1's design): `train` is all an agent may be trained on, `validation` is for model
# selection and tuning, `test` is scored only. The test split holds contours and fault classes
# that train does not: v1's held-out contours (an ellipse, a pentagon, the faster triangle) and
# fault classes (the paper's fault, a stuck joint, a torque-limit drop, dropouts), and two
# families new in v2: a five-pointed star (a non-convex contour with five acute corners) and a
# rounded slot (straight edges joined by 3 cm arcs) under a compound fault (loss of
# effectiveness on joint 1 AND a bias torque on joint 2, with independent onsets; train holds
# single faults only).
#
# Seeds. `seeds` (top level: the default; per scenario: its own) is the number of seeds a
# scenario is scored with (seeds first_seed .. first_seed + seeds - 1), to be set so that the
# paired 95 % interval of CCCANTSMC-tuned over CCCANTSMC is within +-5 % (issue 14, item 5),
# at most 50 (the issue's bound; a scenario that would need more is to be redesigned). At
# freezing time it was 10 everywhere (the leaderboard's floor), waiting for the v2 tuned
# baseline. With it, no scenario gets within +-5 % at 50 seeds (+-6.5 % to +-25 %; 86 to 1,281
# seeds would be needed: docs/data/resolution_v2.json, `python -m contour_env.bench.resolution
# --seeds 50`), so every one is scored at the bound, 50: intervals about 2.2 times narrower than
# at 10. The counts are outside the frozen hash: raising them changes no scenario.
# `deterministic: true` marks a scenario with nothing random (`paper`, `paper_nofault`): it is
# scored once; ten identical seeds with a zero-width interval would say nothing.
#
# Each scenario is a Scenario.from_dict mapping; `defaults` is merged in first (mappings merged
# key by key, everything else replaced) unless the scenario says `inherit_defaults: false`.
# World specs name their class in `type` (see contour_env.model.world).

version: 2
frozen_hash: 1534b14ec2b76fb4
seeds: 50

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
  actuator: {torque_limit_nm: [50.0, 150.0], time_constant_s: [0.0005, 0.002]}
  sensor: {delay_ticks: [1, 2], encoder_bits: [17, 19], velocity_cutoff_hz: [150.0, 400.0]}

scenarios:
  # ------------------------------------------------------------------ the paper (as in v1)
  paper:
    split: test
    deterministic: true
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
    deterministic: true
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
  tri_nominal_v2:
    split: train
    description: triangle on the drive chain, mismatch, friction, disturbance
    contour: {type: paper_triangle}
    # The start the frozen hash was made with (see the note at `defaults`).
    q0: &tri_q0 [-0.057562921169951764, 0.8956647938578649]
  tri_loe_v2:
    split: train
    description: triangle, loss of effectiveness 20-60 % on both joints
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], onset_s: [0.8, 2.2]}]
  tri_bias_v2:
    split: train
    description: triangle, bias torque 5-20 N m on joint 2
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: BiasTorqueSpec, bias_nm: [5.0, 20.0], joints: [false, true],
                onset_s: [0.8, 2.2]}]
  tri_mismatch_v2:
    split: train
    description: triangle, masses and inertias 20 % off, centres of mass 10 % off
    contour: {type: paper_triangle}
    q0: *tri_q0
    uncertainty: {mass_scale: [0.8, 1.2], inertia_scale: [0.8, 1.2], com_scale: [0.9, 1.1]}
  tri_payload_v2:
    split: train
    description: triangle, payload 0-0.5 kg at the tip
    contour: {type: paper_triangle}
    q0: *tri_q0
    uncertainty: {mass_scale: [0.9, 1.1], inertia_scale: [0.9, 1.1], payload_kg: [0.0, 0.5]}
  tri_noise_v2:
    split: train
    description: triangle, angle noise 1e-5 to 5e-5 rad before the encoder grid
    contour: {type: paper_triangle}
    q0: *tri_q0
    sensor: {q_noise_std_rad: [1.0e-5, 5.0e-5]}
  square_loe_v2:
    split: train
    description: square, loss of effectiveness on joint 1
    contour: {type: polyline, vertices: [[0.25, 0.05], [0.25, 0.2], [0.1, 0.2], [0.1, 0.05]],
              durations: 0.75, closed: true}
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], joints: [true, false],
                onset_s: [0.8, 2.2]}]
  circle_bias_v2:
    split: train
    description: circle of 6 cm, bias torque on joint 1
    contour: {type: circle, center: [0.2, 0.12], radius: 0.06, period_s: 3.0}
    world:
      faults: [{type: BiasTorqueSpec, bias_nm: [5.0, 20.0], joints: [true, false],
                onset_s: [0.8, 2.2]}]

  # ------------------------------------------------------------------ validation
  tri_slow_drive_v2:
    split: validation
    description: triangle, the slow end of the chain (2 ticks delay, 1.5-2 ms lag, 150-200 Hz)
    contour: {type: paper_triangle}
    q0: *tri_q0
    actuator: {time_constant_s: [0.0015, 0.002]}
    sensor: {delay_ticks: 2, velocity_cutoff_hz: [150.0, 200.0]}
  tri_saturation_v2:
    split: validation
    description: triangle, the weak end of the drives (50-80 N m)
    contour: {type: paper_triangle}
    q0: *tri_q0
    actuator: {torque_limit_nm: [50.0, 80.0]}
  tri_paperfault_v2:
    split: validation
    description: triangle from the reference, the paper's fault with random onset and size
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: PaperFaultSpec, onset_s: [0.8, 2.2], scale: [0.5, 1.0]}]
  square_mismatch_v2:
    split: validation
    description: square, masses and inertias 20 % off
    contour: {type: polyline, vertices: [[0.25, 0.05], [0.25, 0.2], [0.1, 0.2], [0.1, 0.05]],
              durations: 0.75, closed: true}
    uncertainty: {mass_scale: [0.8, 1.2], inertia_scale: [0.8, 1.2]}
  circle_nominal_v2:
    split: validation
    description: circle of 6 cm, mismatch, friction, disturbance
    contour: {type: circle, center: [0.2, 0.12], radius: 0.06, period_s: 3.0}

  # ------------------------------------------------------------------ test
  tri_stuck_v2:
    split: test
    description: triangle, joint 2's drive freezes at its torque
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: StuckJointSpec, joints: [false, true], onset_s: [0.8, 2.2],
                sigma_per_s: 50.0}]
  tri_limit_drop_v2:
    split: test
    description: triangle, both drives derate to 30-50 N m (thermal derating)
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: TorqueLimitDropSpec, limit_nm: 100.0, fraction: [0.3, 0.5],
                onset_s: [0.8, 2.2]}]
  tri_dropout_v2:
    split: test
    description: triangle, intermittent dropouts of both drives (10-30 % duty)
    contour: {type: paper_triangle}
    q0: *tri_q0
    world:
      faults: [{type: DropoutSpec, period_s: [0.1, 0.3], duty: [0.1, 0.3], onset_s: [0.8, 2.2],
                sigma_per_s: 1000.0}]
  tri_fast_v2:
    split: test
    description: the triangle at 1.5 times the feed rate (2 s), the paper's fault
    contour: {type: paper_triangle, time_scale: 0.6666667}
    q0: *tri_q0
    world:
      faults: [{type: PaperFaultSpec, onset_s: [0.6, 1.4], scale: [0.5, 1.0]}]
  ellipse_paperfault_v2:
    split: test
    description: an ellipse (Lissajous 1:1), the paper's fault
    contour: {type: lissajous, center: [0.2, 0.15], amplitude: [0.08, 0.05],
              freq: [0.3333333333333333, 0.3333333333333333], duration_s: 3.0}
    world:
      faults: [{type: PaperFaultSpec, onset_s: [0.8, 2.2], scale: [0.5, 1.0]}]
  pentagon_loe_v2:
    split: test
    description: a regular pentagon of circumradius 7 cm, loss of effectiveness
    contour: {type: polyline, vertices: [[0.27, 0.15], [0.2216, 0.2166], [0.1434, 0.1912],
                                         [0.1434, 0.1088], [0.2216, 0.0834]],
              durations: 0.6, closed: true}
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], onset_s: [0.8, 2.2]}]
  # New in v2: a held-out contour family (non-convex, acute corners) with a train fault class.
  star_loe_v2:
    split: test
    description: a five-pointed star (radii 7 and 2.8 cm), loss of effectiveness
    contour: {type: polyline, vertices: [[0.27, 0.15], [0.2227, 0.1665], [0.2216, 0.2166],
                                         [0.1913, 0.1766], [0.1434, 0.1911], [0.172, 0.15],
                                         [0.1434, 0.1089], [0.1913, 0.1234], [0.2216, 0.0834],
                                         [0.2227, 0.1335]],
              durations: 0.3, closed: true}
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], onset_s: [0.8, 2.2]}]
  # New in v2: a held-out contour family (lines and arcs) with a held-out fault class (two
  # faults at once).
  slot_compound_v2:
    split: test
    description: a rounded slot (16 x 12 cm, 3 cm corners), loss of effectiveness on joint 1
      and a bias torque on joint 2
    contour: {type: polyline, vertices: [[0.12, 0.08], [0.28, 0.08], [0.28, 0.2], [0.12, 0.2]],
              durations: [0.9, 0.6, 0.9, 0.6], corner_radius: 0.03, closed: true}
    world:
      faults: [{type: LossOfEffectivenessSpec, rho: [0.2, 0.6], joints: [true, false],
                onset_s: [0.8, 2.2]},
               {type: BiasTorqueSpec, bias_nm: [5.0, 20.0], joints: [false, true],
                onset_s: [0.8, 2.2]}]
