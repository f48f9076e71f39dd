name: CCCANTSMC-tuned
controller: CCCANTSMC
params:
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
tuning:
  objective: geometric mean over scenarios of contour RMS / CCCANTSMC (paper gains)
  constraint: 'train chattering / the untuned law''s (geometric mean over scenarios,
    seeds paired) <= 1: Optuna constraint (trial.set_constraint(''chattering'', ratio
    - 1); feasible when <= 0), modelled by the TPE sampler; the best feasible trial
    is kept'
  best_value: 0.14651546269884563
  chattering_ratio: 0.22520924326243288
  searched:
    c1_scale:
    - 0.02
    - 4.0
    - log
    c2_scale:
    - 0.02
    - 4.0
    - log
    upsilon_scale:
    - 0.005
    - 3.0
    - log
    xi:
    - 0.5
    - 200.0
    - log
    mu:
    - 0.2
    - 0.9
    - uniform
    kp_c:
    - 10.0
    - 5000000.0
    - log
    kd_c:
    - 1.0
    - 100000.0
    - log
  best_values:
    c1_scale: 1.7591863587932082
    c2_scale: 0.16346397278049293
    upsilon_scale: 0.010962107465595498
    xi: 3.9078839423193776
    mu: 0.3564127857873076
    kp_c: 395685.5725700946
    kd_c: 69.91920278001261
  trials: 400
  trials_infeasible: 3
  trials_this_worker: 400
  best_trial: 282
  study: cccantsmc-v2-train-8sc-10seeds-2204ca30
  storage: sqlite:///out/tune_cccantsmc.db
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
  wall_time_s: 299.6
  git_commit: 0df486823639d36993fdf36672d71d035841574d
  date: '2026-12-16T15:47:26+00:00'
