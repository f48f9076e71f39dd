"""Generated training scenarios: each train scenario's world on a random contour (``--shapes``).

Six of suite v2's eight train scenarios are the paper's triangle, so an agent trained on the
split learns that triangle's three corners; on validation it gains far less on the square and
nothing on the circle (docs/results_v2.md). ``train.py --shapes N`` adds N scenarios to the
training mix, each a copy of one train scenario (round-robin: its faults, drive chain, sensing,
mismatch and initial-state spread) on a contour drawn by :func:`random_contour`. They are
drawn once per run from ``--shape-seed`` (default 0, so the seeds of one configuration train
on the same shapes), recorded whole in the run's ``config.yaml`` and never scored: validation
and every leaderboard stay on the suite's own scenarios.

The family (the box, sizes and speeds span the train and validation contours: the
triangle's 0.2-0.28 m edges, the 15 cm square, the 6 cm circle):

* with probability 3/4 a polygon of K = 3..8 corners, star-shaped about its centre (so it
  never crosses itself): corner k at angle ``2 pi k / K`` plus a common offset and a jitter of
  up to 0.3 of the even spacing, at a radius of ``U(0.55, 1)`` times a common scale that
  makes the perimeter ``P ~ U(0.5, 0.7)`` m (the train square's is 0.6 m, the triangle's
  0.68 m); at a constant speed ``v ~ U(0.2, 0.28)`` m/s, the train split's polygons', so one
  lap in ``P / v``, 1.79-3.5 s (to 10 ms), either way round; no edge shorter than 15 mm;
* else an axis-aligned ellipse (a Lissajous curve with fx = fy = 1/T), semi-axes
  ``U(0.03, 0.08)`` m, one lap in ``T ~ U(2.5, 3.5)`` s (to 10 ms), either way round;
* centre uniform in [0.15, 0.25] x [0.10, 0.20] m; a draw the arm cannot follow (the
  scenario's own reachability check) is drawn again, of the same kind.

The polygons' speed and size were set after two rounds, each three seeds on 8 shapes that gained
less on validation than the split alone (docs/results_v2.md): commit ff5ed95 drew them at radius
``R * U(0.55, 1)`` with ``R ~ U(0.05, 0.09)`` m and a lap of ``T ~ U(2.5, 3.5)`` s, about half
the train split's speed, where the base tracks them to 0.16-0.38 mm against the triangles'
0.95 mm; commit 192119a at the train speed with that lap, so perimeters of 0.5-0.98 m, one of
them beyond the faulted drives of its world (the base at 93 mm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "GUARD_SHAPE_SEED",
    "MAX_SHAPES",
    "check_guard_seed",
    "TIMINGS",
    "guard_scenarios",
    "random_contour",
    "shape_name",
    "shape_scenarios",
]

#: The most generated scenarios one run may add (each takes at least one env).
MAX_SHAPES = 256
#: The guard's draw seed by default (``--guard-shape-seed`` of ``train.py`` and
#: ``contour_env.learn.revalidate``): apart from ``--shape-seed``'s default, 0.
GUARD_SHAPE_SEED = 1

_CENTER_LO = (0.15, 0.10)
_CENTER_HI = (0.25, 0.20)
_MIN_EDGE_M = 0.015


#: The polygons' timing laws: ``speed`` (the family above: one constant speed) or ``edge``
#: (the same corners and lap, every edge the same time, so the speed changes at each corner
#: as on the paper triangle, whose hypotenuse is 1.41x faster than its legs).
TIMINGS = ("speed", "edge")


def _check_timing(timing: str) -> None:
    if timing not in TIMINGS:
        raise ValueError(f"--shape-timing must be one of {', '.join(TIMINGS)}, got {timing!r}")


def random_contour(
    rng: np.random.Generator, polygon: bool | None = None, timing: str = "speed"
) -> dict[str, Any]:
    """One contour of the family above, as the plain data of a suite entry's ``contour``:
    a polygon or an ellipse as ``polygon`` says, else drawn (3 in 4 a polygon); a polygon
    timed by ``timing`` (:data:`TIMINGS`; the draws are the same either way)."""
    _check_timing(timing)
    if polygon is None:
        polygon = bool(rng.random() < 0.75)
    center = rng.uniform(_CENTER_LO, _CENTER_HI)
    # The ellipses' lap, in whole 10 ms (whole agent steps). A polygon replaces it with P / v
    # below, but the draw stays: dropping it would change every later draw of a seed, so the
    # shapes that recorded runs trained on (docs/img/shapes.png) would no longer rebuild.
    lap_s = round(float(rng.uniform(2.5, 3.5)), 2)
    forward = bool(rng.random() < 0.5)
    if polygon:
        while True:
            k = int(rng.integers(3, 9))
            spacing = 2 * math.pi / k
            angles = rng.uniform(0, 2 * math.pi) + spacing * (
                np.arange(k) + rng.uniform(-0.3, 0.3, size=k)
            )
            unit = rng.uniform(0.55, 1.0, size=k)[:, None] * np.stack(
                [np.cos(angles), np.sin(angles)], axis=1
            )
            unit_perimeter = np.sum(np.linalg.norm(np.roll(unit, -1, axis=0) - unit, axis=1))
            speed = rng.uniform(0.2, 0.28)
            target = rng.uniform(0.5, 0.7)  # the perimeter: the train square's and triangle's
            lap_s = round(float(target / speed), 2)
            pts = center + unit * (target / unit_perimeter)
            pts = np.round(pts[::-1] if not forward else pts, 5)
            edges = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
            if edges.min() >= _MIN_EDGE_M:
                break
        vertices = [[float(x), float(y)] for x, y in pts]
        vertices.append(list(vertices[0]))
        perimeter = float(np.sum(edges))
        if timing == "edge":
            # The same lap (P / v, to 10 ms): each of the k edges a k-th of it.
            return {
                "type": "polyline",
                "vertices": vertices,
                "durations": [lap_s / k] * k,
                "closed": True,
            }
        return {
            "type": "polyline",
            "vertices": vertices,
            "speed": perimeter / lap_s,
            "closed": True,
        }
    axes = rng.uniform(0.03, 0.08, size=2)
    return {
        "type": "lissajous",
        "center": [round(float(c), 5) for c in center],
        "amplitude": [round(float(a), 5) for a in axes],
        "freq": [1.0 / lap_s, 1.0 / lap_s],
        "phase": [math.pi / 2 if forward else -math.pi / 2, 0.0],
        "duration_s": lap_s,
    }


def shape_name(base: str, i: int) -> str:
    """The name of generated scenario ``i``, on ``base``'s world."""
    return f"{base}_shape{i}"


def shape_scenarios(
    bases: Sequence[Any], n: int, seed: int = 0, timing: str = "speed", flag: str = "--shapes"
) -> dict[str, Any]:
    """``n`` generated scenarios: scenario i is ``bases[i % len(bases)]`` (Scenario objects)
    on a contour drawn by :func:`random_contour` from ``numpy.random.default_rng(seed)``, its
    arm starting on the contour's first point (the ``q0: reference`` of a suite entry), its
    polygons timed by ``timing`` (:data:`TIMINGS`). Keyed by :func:`shape_name`, in order.
    ``flag``: the option that gave ``n``, named in the errors (its seed option: ``flag``
    without its last letter, and ``-seed``)."""
    from contour_env.model.scenarios import Scenario

    seed_flag = f"{flag[:-1]}-seed"
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 0 <= n <= MAX_SHAPES:
        raise ValueError(f"{flag} must be an integer in [0, {MAX_SHAPES}], got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"{seed_flag} must be a non-negative integer, got {seed!r}")
    _check_timing(timing)
    if n and not bases:
        raise ValueError(f"{flag} needs at least one training scenario to copy")
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {}
    for i in range(n):
        base = bases[i % len(bases)]
        d = base.to_dict()
        d.pop("name")
        d["description"] = f"{base.name}'s world on generated contour {i} (seed {seed})"
        d["q0"] = "reference"
        polygon = bool(rng.random() < 0.75)  # kept through the redraws: they keep the odds
        for _ in range(1000):
            d["contour"] = random_contour(rng, polygon, timing)
            try:
                sc = Scenario.from_dict(d, name=shape_name(base.name, i))
            except ValueError:  # not reachable: draw again
                continue
            break
        else:  # pragma: no cover - the box lies well inside the reach
            raise RuntimeError(f"no reachable contour in 1000 draws for {base.name!r}")
        out[sc.name] = sc
    return out


def check_guard_seed(seed: int, shape_seed: int | None, whose: str) -> None:
    """ValueError where the guard's draw would be the shapes trained on: ``seed`` (the guard's,
    ``--guard-shape-seed``) equal to ``shape_seed``, the seed of the shapes ``whose`` names
    (None: the run trains on no generated shapes). ``train.py`` and
    :func:`contour_env.learn.revalidate.revalidate` both check with it."""
    if shape_seed is not None and int(seed) == int(shape_seed):
        raise ValueError(
            f"--guard-shape-seed {seed} is the seed of the shapes {whose}: the guard would be "
            "those shapes; give another"
        )


def guard_scenarios(bases: Sequence[Any], n: int, seed: int = GUARD_SHAPE_SEED) -> dict[str, Any]:
    """``n`` generated scenarios that guard a validator against harm (``--guard-shapes``):
    :func:`shape_scenarios` (``speed`` timing) named ``<base>_guard<i>``, so that they never
    share a name with the shapes a run trains on."""
    made = shape_scenarios(bases, n, seed, flag="--guard-shapes")
    out = {}
    for i, sc in enumerate(made.values()):
        base = bases[i % len(bases)].name
        name = f"{base}_guard{i}"
        out[name] = sc.replace(
            name=name, description=f"{base}'s world on guard contour {i} (seed {seed})"
        )
    return out
