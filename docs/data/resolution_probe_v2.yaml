# Probe for the +-5 % seed rule (issue 14, item 5): what does a v2 triangle have to give up before
# 50 paired seeds resolve CCCANTSMC-tuned / CCCANTSMC within +-5 %? Each scenario below is
# v2's `tri_nominal_v2` with one more group of its per-episode draws fixed at the middle of its
# v2 range. Not a suite: nothing is trained, tuned or scored on it.
#
#   python -m contour_env.bench.resolution --scenario-file docs/data/resolution_probe_v2.yaml \
#       --seeds 50 --out docs/data/resolution_probe_v2.json --force
#
# The defaults are suite_v2.yaml's, with the triangle's start written out as the suite writes it
# (q0: reference is numpy's arccos, whose last bit depends on the CPU; see suite_v2.yaml).
version: 2
defaults:
  q0: [-0.057562921169951764, 0.8956647938578649]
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
  probe_as_v2:
    description: tri_nominal_v2 as in the suite (every draw)
    contour: {type: paper_triangle}
  probe_drive_fixed:
    description: the drive chain fixed (100 N m, 1.25 ms, 1 tick, 18 bits, 275 Hz)
    contour: {type: paper_triangle}
    actuator: {torque_limit_nm: 100.0, time_constant_s: 0.00125}
    sensor: {delay_ticks: 1, encoder_bits: 18, velocity_cutoff_hz: 275.0}
  probe_all_fixed:
    description: and the plant, friction and disturbance magnitudes fixed (q0 and phase drawn)
    contour: {type: paper_triangle}
    uncertainty: {mass_scale: 1.0, inertia_scale: 1.0}
    world:
      friction: {viscous_nm_s: 0.5, coulomb_nm: 0.3}
      disturbances:
        - {type: SinusoidDisturbanceSpec, amplitude_nm: 1.75, frequency_hz: 1.15,
           phase_rad: [0.0, 6.283185]}
    actuator: {torque_limit_nm: 100.0, time_constant_s: 0.00125}
    sensor: {delay_ticks: 1, encoder_bits: 18, velocity_cutoff_hz: 275.0}
  probe_all_fixed_q0:
    description: and the initial state fixed (only the disturbance's phase drawn)
    contour: {type: paper_triangle}
    q0_spread_rad: 0.0
    uncertainty: {mass_scale: 1.0, inertia_scale: 1.0}
    world:
      friction: {viscous_nm_s: 0.5, coulomb_nm: 0.3}
      disturbances:
        - {type: SinusoidDisturbanceSpec, amplitude_nm: 1.75, frequency_hz: 1.15,
           phase_rad: [0.0, 6.283185]}
    actuator: {torque_limit_nm: 100.0, time_constant_s: 0.00125}
    sensor: {delay_ticks: 1, encoder_bits: 18, velocity_cutoff_hz: 275.0}
  probe_all_fixed_60nm:
    description: probe_all_fixed at the low end of the torque range (60 N m)
    contour: {type: paper_triangle}
    uncertainty: {mass_scale: 1.0, inertia_scale: 1.0}
    world:
      friction: {viscous_nm_s: 0.5, coulomb_nm: 0.3}
      disturbances:
        - {type: SinusoidDisturbanceSpec, amplitude_nm: 1.75, frequency_hz: 1.15,
           phase_rad: [0.0, 6.283185]}
    actuator: {torque_limit_nm: 60.0, time_constant_s: 0.00125}
    sensor: {delay_ticks: 1, encoder_bits: 18, velocity_cutoff_hz: 275.0}
  probe_all_fixed_150nm:
    description: probe_all_fixed at the high end of the torque range (150 N m)
    contour: {type: paper_triangle}
    uncertainty: {mass_scale: 1.0, inertia_scale: 1.0}
    world:
      friction: {viscous_nm_s: 0.5, coulomb_nm: 0.3}
      disturbances:
        - {type: SinusoidDisturbanceSpec, amplitude_nm: 1.75, frequency_hz: 1.15,
           phase_rad: [0.0, 6.283185]}
    actuator: {torque_limit_nm: 150.0, time_constant_s: 0.00125}
    sensor: {delay_ticks: 1, encoder_bits: 18, velocity_cutoff_hz: 275.0}
