# An example sweep: python train/sweep.py train/sweep_example.yaml (schema: README "Running on a
# cluster" and contour_env.learn.sweep). PPO residual agents on the train split, two learning
# rates x two seeds = 4 trials of 2 minutes each, validated on three validation scenarios,
# ASHA pruning on the best validation score.
name: ppo_residual_lr
algo: ppo
mode: residual
seeds: [0, 1]
budget:
  minutes: 2            # --max-minutes of every trial (training stops, then saves)
  timesteps: 1000000    # --timesteps; here the time budget ends the trials first
options:                # train.py options (names without the leading dashes)
  val_scenarios: [paper_nofault, tri_saturation_v2, circle_nominal_v2]
  eval_freq: 1800       # env steps between validations (a PPO update is 1600 steps: 8 envs,
                        # one per train-split scenario, x n_steps 200)
  eval_seeds: 1
  checkpoint_freq: 0
hyperparams:            # --hyperparams: over agents/hyperparams/v2/ppo_residual.yml (suite v2)
  n_steps: 200
space:                  # a list is a grid dimension; {uniform: [lo, hi]} and the like: Optuna
  hyperparams.learning_rate: [1.0e-4, 1.0e-3]
pruning:                # ASHA: stop a trial whose best validation score lags at a rung
  grace_period: 3600    # env steps before the first rung (then 7200, 14400, ...)
  reduction_factor: 2
resources:
  cpus_per_trial: 1
