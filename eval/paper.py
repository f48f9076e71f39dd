"""Thin front end: the paper scenario beside Table 2, and Figs. 6-8 (see
contour_env.bench.paper)."""

from contour_env.bench.paper import main

if __name__ == "__main__":
    raise SystemExit(main())
