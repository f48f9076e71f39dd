name: PID-tuned
controller: PID
params:
  kp:
  - 12731.066647059304
  - 12731.066647059304
  ki:
  - 128.68163517519667
  - 128.68163517519667
  kd:
  - 423.48632451354894
  - 423.48632451354894
tuning:
  objective: geometric mean over scenarios of contour RMS / CCCANTSMC (paper gains)
  constraint: 'train chattering / the untuned law''s (geometric mean over scenarios,
    seeds paired) <= 1: Optuna constraint (trial.set_constraint(''chattering'', ratio
    - 1); feasible when <= 0), modelled by the TPE sampler; the best feasible trial
    is kept'
  best_value: 0.3281674565324973
  chattering_ratio: 0.8312097229164973
  searched:
    kp_scale:
    - 0.1
    - 10.0
    - log
    ki_scale:
    - 0.01
    - 30.0
    - log
    kd_scale:
    - 0.1
    - 10.0
    - log
  best_values:
    kp_scale: 2.829125921568734
    ki_scale: 0.8578775678346445
    kd_scale: 0.6515174223285368
  trials: 200
  trials_infeasible: 21
  trials_this_worker: 200
  best_trial: 172
  study: pid-v2-train-8sc-10seeds-281a715a
  storage: sqlite:///out/tune_pid.db
  split: train
  scenarios:
    tri_nominal_v2: 27447cf1771d445a
    tri_loe_v2: 1d58cc90cff73e2a
    tri_bias_v2: a566f31ff7fd4348
    tri_mismatch_v2: e2eed014ff28f4ba
    tri_payload_v2: 47cf7ee5c12ea46c
    tri_noise_v2: 1147eca30d22fe2f
    square_loe_v2: 3a5a318a0fb18be5
    circle_bias_v2: d8b280330fdac91c
  suite_version: 2
  seeds:
  - 0
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  - 9
  sampler: optuna TPESampler(seed=0; constrained), optuna 5.1.0
  wall_time_s: 123.0
  git_commit: 222700948123859f94a3e20a1c21df87ab75c49f
  date: '2026-12-16T15:41:19+00:00'
