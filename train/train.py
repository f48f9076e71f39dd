"""Thin front end: train one SB3 agent (contour_env.learn.training; see README, "Train")."""

from contour_env.learn.training import main

if __name__ == "__main__":
    raise SystemExit(main())
