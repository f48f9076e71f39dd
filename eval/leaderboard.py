"""Thin front end: score every method on the scenario suite (see contour_env.bench.leaderboard)."""

from contour_env.bench.leaderboard import main

if __name__ == "__main__":
    raise SystemExit(main())
