"""Thin front end: Optuna search of CCCANTSMC's or PID's gains on a suite's train split, the
chattering constrained to the untuned law's (contour_env.learn.tuning).

    python train/tune.py --controller PID --trials 200 --seeds 5
"""

from contour_env.learn.tuning import main

if __name__ == "__main__":
    raise SystemExit(main())
