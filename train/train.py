"""Thin front end: train one SB3 agent (contour_env.training; see README, "Train")."""

from contour_env.training import main

if __name__ == "__main__":
    raise SystemExit(main())
