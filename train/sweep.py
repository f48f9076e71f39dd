"""Thin front end: a training sweep on Ray Tune (contour_env.learn.sweep; see README,
"Running on a cluster")."""

from contour_env.learn.sweep import main

if __name__ == "__main__":
    raise SystemExit(main())
