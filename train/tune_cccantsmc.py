"""Thin front end: Optuna search of CCCANTSMC's gains on a suite's train split
(contour_env.learn.tuning; ``train/tune.py --controller CCCANTSMC``)."""

from contour_env.learn.tuning import main

if __name__ == "__main__":
    raise SystemExit(main(controller="CCCANTSMC"))
