"""Thin front end: score every method on the scenario suite (see contour_env.leaderboard)."""

from contour_env.leaderboard import main

if __name__ == "__main__":
    raise SystemExit(main())
