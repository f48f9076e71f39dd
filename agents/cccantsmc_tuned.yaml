name: CCCANTSMC-tuned
controller: CCCANTSMC
params:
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
tuning:
  objective: geometric mean over scenarios of contour RMS / CCCANTSMC (paper gains)
  best_value: 0.6456984758651418
  trials: 100
  split: train
  scenarios:
    tri_nominal: 7c2b3311534f8d48
    tri_loe: 73b0261b40e7118e
    tri_bias: 7b9444bd7af621a8
    tri_mismatch: e73968cb576e9d2c
    tri_payload: a752dc374ae0012e
    tri_noise: 59e318580aaa0c3c
    tri_lag: 39002dc1bd6f4d2f
    square_loe: 934b7e1d10768b5c
    circle_bias: c0efe44770b8c8ee
  suite_version: 1
  seeds:
  - 0
  - 1
  - 2
  sampler: optuna TPESampler(seed=0), optuna 5.1.0
  wall_time_s: 342.0
  git_commit: cf01cc6cdeec07062b1ff3ab0791d8047220a865
  date: '2026-12-13T23:28:33+00:00'
