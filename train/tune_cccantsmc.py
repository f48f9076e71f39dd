"""Thin front end: Optuna search of CCCANTSMC's gains on the train split
(contour_env.learn.tuning)."""

from contour_env.learn.tuning import main

if __name__ == "__main__":
    raise SystemExit(main())
