"""Thin front end: Optuna search of CCCANTSMC's gains on the train split (contour_env.tuning)."""

from contour_env.tuning import main

if __name__ == "__main__":
    raise SystemExit(main())
