"""Draw the generated training contours of ``train.py --shapes N`` beside the train split's.

    python eval/plot_shapes.py --shapes 8 --shape-seed 0 --out docs/img/shapes.png --force

The shapes are the ones a run with the same ``--shapes``/``--shape-seed`` trains on (on suite
v2's train split, the default), drawn from the same seed; the train split's own contours are
drawn in grey underneath. ``--guard`` draws the validator's guard contours instead, as
``--guard-shapes N --guard-shape-seed S`` of ``train.py`` and ``contour_env.learn.revalidate``
make them (the same draws, under the guard's names; the seed's default is then the guard's, 1):

    python eval/plot_shapes.py --guard --shapes 16 --out docs/img/guard_shapes.png --force

The format follows the suffix of ``--out``: ``.png`` (the default), ``.pdf`` or ``.svg``. An
existing ``--out`` file is replaced only with ``--force`` (both commands above redraw a
committed figure); without it the command stops with one line before drawing anything.
Needs matplotlib (the ``plot`` extra).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from contour_env.learn.atomic import file_in_the_way, unwritable, write_atomic  # noqa: E402
from contour_env.learn.shapes import (  # noqa: E402
    GUARD_SHAPE_SEED,
    MAX_SHAPES,
    guard_scenarios,
    shape_scenarios,
)
from contour_env.model.scenarios import get_scenario, scenarios_in_split  # noqa: E402


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = -1
    if not 1 <= n <= MAX_SHAPES:
        raise argparse.ArgumentTypeError(
            f"--shapes must be an integer in [1, {MAX_SHAPES}], got {text}"
        )
    return n


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shapes", type=_count, default=8, help="how many shapes (default 8)")
    p.add_argument(
        "--shape-seed",
        type=int,
        help=f"their seed (default 0; with --guard, the guard's {GUARD_SHAPE_SEED})",
    )
    p.add_argument(
        "--guard",
        action="store_true",
        help="draw the guard contours of --guard-shapes N --guard-shape-seed S instead",
    )
    p.add_argument(
        "--out",
        type=Path,
        help="the figure to write: .png, .pdf or .svg (default docs/img/shapes.png, with "
        "--guard docs/img/guard_shapes.png)",
    )
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    args = p.parse_args(argv)
    if args.out is None:
        args.out = Path("docs/img/guard_shapes.png" if args.guard else "docs/img/shapes.png")
    if args.out.is_dir():
        p.error(f"--out {args.out}: is a folder; expected the PNG file to write")
    fmt = _FORMATS.get(args.out.suffix.lower())
    if fmt is None:
        p.error(
            f"--out {args.out}: suffix {args.out.suffix or '(none)'!r} is not one of "
            f"{', '.join(_FORMATS)}; expected the figure's file"
        )
    if args.out.exists() and not args.force:
        p.error(f"--out {args.out}: exists; pass --force to replace it")
    blocker = file_in_the_way(args.out.parent)
    if blocker is not None:
        p.error(f"--out {args.out}: {blocker} is a file, not a folder")
    if not args.out.parent.is_dir():
        p.error(f"--out {args.out}: folder {args.out.parent} does not exist")
    denied = unwritable(args.out.parent)
    if denied is not None:
        p.error(f"--out {args.out}: {denied[0]} cannot be written ({denied[1]})")
    if args.shape_seed is not None and args.shape_seed < 0:
        p.error(f"--shape-seed must be a non-negative integer, got {args.shape_seed}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    train = [get_scenario(n, suite=2) for n in scenarios_in_split("train", suite=2)]
    seed = args.shape_seed
    if seed is None:
        seed = GUARD_SHAPE_SEED if args.guard else 0
    if args.guard:
        shapes = guard_scenarios(train, args.shapes, seed)
        title = f"--guard-shapes {args.shapes} --guard-shape-seed {seed} (dot: start)"
    else:
        shapes = shape_scenarios(train, args.shapes, seed)
        title = f"--shapes {args.shapes} --shape-seed {seed} (dot: start)"
    fig, ax = plt.subplots(figsize=(6.4, 5.2), constrained_layout=True)
    seen = set()
    for sc in train:
        xy = sc.contour.sample(600)
        key = xy.round(6).tobytes()
        if key in seen:  # six train scenarios share the paper's triangle
            continue
        seen.add(key)
        ax.plot(xy[:, 0], xy[:, 1], color="0.6", lw=2.5, zorder=1)
    ax.plot([], [], color="0.6", lw=2.5, label="train split's contours")
    colors = plt.get_cmap("tab10")
    for i, (name, sc) in enumerate(shapes.items()):
        xy = sc.contour.sample(600)
        (line,) = ax.plot(xy[:, 0], xy[:, 1], lw=1.3, color=colors(i % 10), zorder=2)
        start, _, _ = sc.contour.reference(0.0)
        ax.plot(*start, "o", ms=4, color=line.get_color(), zorder=3)
        label = name.replace("_v2_guard", " guard #").replace("_v2_shape", " #")
        ax.plot([], [], lw=1.3, color=line.get_color(), label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    write_atomic(args.out, lambda path: fig.savefig(path, dpi=110, format=fmt))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
