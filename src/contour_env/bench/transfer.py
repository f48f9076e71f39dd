"""How far does an agent's gain carry beyond its training contours? A diagnostic.

Six of suite v2's eight train scenarios are the paper's triangle, and the agents gain on the
triangles of every split and stay near their base on the other contours
(docs/results_v2.md). This probe asks why: it scores an agent and its own base controller
(the law and gains of the agent's env, residual zero) on one training world (default
``tri_nominal_v2``: its mismatch, friction, disturbance, drive chain and sensing) on a fixed
family of contours, seeds paired:

* ``triangle``: the paper triangle as the world has it, then changed one way at a time
  (constant speed instead of one second per edge, started at its second corner, clockwise,
  moved, turned, scaled, a faster timing);
* ``corners``: the triangle with the two corners of its hypotenuse sharper or blunter (the
  third corner moved along the hypotenuse's perpendicular bisector), 1 s per edge;
* ``polygons``: other closed polylines at a constant 0.24 m/s (an equilateral triangle, a
  square, a pentagon, a five- and a three-pointed star).

None of them is a suite scenario: the probes are built here, from the world's own spec with
the contour replaced (the arm starting on the contour's first point), so nothing of the
validation or test split is scored. A ratio below 1 is a gain over the base on that contour.

    python -m contour_env.bench.transfer --agent agents/v2/ppo_history_smooth_v2 \\
        [--agent ...] [--world tri_nominal_v2] [--seeds 20] [--out FILE.json]

prints one table per agent; ``--out`` writes the rows as JSON (atomically; an existing file
only with ``--force``), the source of the table in docs/results_v2.md. Every agent must be a
residual one trained on ``--world``'s suite (a v1 agent takes a v1 world, ``--world
tri_nominal``); all of them are checked before the first one runs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from contour_env.bench.runtime import Progress
from contour_env.bench.stats import relative_ci
from contour_env.learn.atomic import out_file_check, write_atomic

__all__ = ["PROBES", "probe_scenarios", "transfer_rows", "main"]

#: The world the probes copy unless told.
WORLD = "tri_nominal_v2"
#: First episode seed: away from the leaderboard's (0..49) and the validator's (10000..).
FIRST_SEED = 20000

_TRI = np.array([[0.3, 0.1], [0.1, 0.3], [0.1, 0.1]])  # the paper triangle's corners
_MID = _TRI[:2].mean(axis=0)  # the hypotenuse's midpoint
_IN = np.array([-1.0, -1.0]) / math.sqrt(2.0)  # from it towards the right angle
_HALF = float(np.linalg.norm(_TRI[0] - _MID))  # half the hypotenuse
_CENTRE = (0.18, 0.15)  # of the regular polygons and stars


def _closed(vertices: np.ndarray, **timing: Any) -> dict[str, Any]:
    v = [[float(x), float(y)] for x, y in np.asarray(vertices, dtype=float)]
    return {"type": "polyline", "vertices": v + [list(v[0])], "closed": True, **timing}


def _per_edge(vertices: np.ndarray) -> dict[str, Any]:
    """The paper triangle's timing: one second per edge."""
    return _closed(vertices, durations=[1.0] * len(vertices))


def _turned(deg: float) -> np.ndarray:
    a = math.radians(deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    c = _TRI.mean(axis=0)
    return c + (_TRI - c) @ rot.T


def _corners(angle_deg: float, scale: float = 1.0) -> np.ndarray:
    """The triangle on the paper's hypotenuse whose two hypotenuse corners are ``angle_deg``
    (45: the paper's), scaled about the hypotenuse's midpoint."""
    apex = _MID + _HALF * math.tan(math.radians(angle_deg)) * _IN
    return _MID + scale * (np.array([_TRI[0], _TRI[1], apex]) - _MID)


def _star(points: int, outer: float, inner: float) -> np.ndarray:
    a = math.pi / 2 + np.arange(2 * points) * math.pi / points
    r = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return np.c_[_CENTRE[0] + r * np.cos(a), _CENTRE[1] + r * np.sin(a)]


def _regular(k: int, radius: float) -> np.ndarray:
    a = math.pi / 2 + np.arange(k) * 2 * math.pi / k
    return np.c_[_CENTRE[0] + radius * np.cos(a), _CENTRE[1] + radius * np.sin(a)]


_PERIMETER = float(np.sum(np.linalg.norm(np.roll(_TRI, -1, axis=0) - _TRI, axis=1)))
_SPEED = 0.24  # m/s, the polygons': inside the train polygons' 0.2-0.28

#: (group, probe, contour spec or None for the world's own contour), in table order.
PROBES: tuple[tuple[str, str, dict[str, Any] | None], ...] = (
    ("triangle", "as in the world", None),
    ("triangle", "constant speed", _closed(_TRI, speed=_PERIMETER / 3.0)),
    ("triangle", "started at its second corner", _per_edge(np.roll(_TRI, -1, axis=0))),
    ("triangle", "clockwise", _per_edge(_TRI[::-1])),
    ("triangle", "moved 3 cm in x", _per_edge(_TRI + [0.03, 0.0])),
    ("triangle", "moved 3 cm in y", _per_edge(_TRI + [0.0, 0.03])),
    ("triangle", "turned 20 deg", _per_edge(_turned(20.0))),
    ("triangle", "turned -20 deg", _per_edge(_turned(-20.0))),
    ("triangle", "scaled 0.8, same timing", _per_edge(_TRI.mean(0) + 0.8 * (_TRI - _TRI.mean(0)))),
    ("triangle", "timing x0.8 (faster)", {"type": "paper_triangle", "time_scale": 0.8}),
    ("corners", "hypotenuse corners 25 deg", _per_edge(_corners(25.0))),
    ("corners", "hypotenuse corners 35 deg", _per_edge(_corners(35.0))),
    ("corners", "hypotenuse corners 55 deg", _per_edge(_corners(55.0))),
    ("corners", "scaled 0.7, corners 45 deg", _per_edge(_corners(45.0, 0.7))),
    ("corners", "scaled 0.7, corners 60 deg", _per_edge(_corners(60.0, 0.7))),
    ("polygons", "equilateral triangle, R 11 cm", _closed(_regular(3, 0.11), speed=_SPEED)),
    ("polygons", "square, R 10 cm", _closed(_regular(4, 0.10), speed=_SPEED)),
    ("polygons", "pentagon, R 10 cm", _closed(_regular(5, 0.10), speed=_SPEED)),
    ("polygons", "five-pointed star, R 10 / 2.5 cm", _closed(_star(5, 0.10, 0.025), speed=_SPEED)),
    ("polygons", "three-pointed star, R 10 / 3 cm", _closed(_star(3, 0.10, 0.03), speed=_SPEED)),
)


def probe_scenarios(
    world: str = WORLD, duration_s: float | None = None
) -> list[tuple[str, str, Any]]:
    """``(group, probe, Scenario)`` for every probe, on ``world`` (a train or validation
    scenario's name; a test-split one raises ValueError: the probes are for looking), each
    episode cut to ``duration_s`` if given (default: the contour's own, one lap)."""
    from contour_env.model.scenarios import SUITES, Scenario, get_scenario, scenarios_in_split

    try:
        sc = get_scenario(world)  # an unknown name: ValueError listing the valid ones
    except ValueError as exc:
        raise ValueError(f"--world: {exc}") from None
    if any(world in scenarios_in_split("test", suite=v) for v in SUITES):
        raise ValueError(
            f"--world {world!r} is a test-split scenario; probe a train or validation world"
        )
    spec = sc.to_dict()
    spec.pop("name", None)
    out = []
    for i, (group, probe, contour) in enumerate(PROBES):
        if contour is None:
            probe_sc = sc
        else:
            d = {**spec, "contour": contour, "q0": "reference"}
            d["description"] = f"{world}'s world on the transfer probe {probe!r}"
            probe_sc = Scenario.from_dict(d, name=f"{world}_transfer{i}")
        if duration_s is not None:
            probe_sc = probe_sc.replace(duration_s=duration_s)
        out.append((group, probe, probe_sc))
    return out


def _base_of(agent) -> Any:
    """The agent's base law: the controller and gains of its own env (residual mode only)."""
    from contour_env.learn.agents import ControllerPolicy, load_agent_config

    kw = load_agent_config(agent)["env_kwargs"] if isinstance(agent, str) else agent.env_kwargs
    mode = kw.get("action_mode", "residual")
    if mode != "residual":
        raise ValueError(
            f"agent {agent!r}: action_mode {mode!r}; the probe compares a residual agent with "
            "its base, so it needs action_mode residual"
        )
    return ControllerPolicy(
        kw.get("controller", "CCCANTSMC"), **(kw.get("controller_kwargs") or {})
    )


def _check_suite(agent, world: str) -> None:
    """Refuse, in one line, an agent path whose records name a suite other than ``world``'s:
    the probe copies one of the agent's own training worlds, as the leaderboard scores an
    agent on its own suite only (an object, or an agent recording no suite, passes)."""
    if not isinstance(agent, str):
        return
    from contour_env.bench.leaderboard import agent_suite_record, check_agent_suite
    from contour_env.model.scenarios import SUITES, get_suite, scenarios_in_split

    label = f"agent {agent!r}"
    found = agent_suite_record(agent, label)
    suites = [get_suite(v) for v in SUITES if world in get_suite(v).scenarios]
    if found is None or not suites:
        return
    rec, src = found
    v = rec["version"]
    same = [s for s in suites if s.version == v]
    if not same:
        where = ", ".join(f"v{s.version}" for s in suites)
        if v in SUITES:
            twin = world.removesuffix("_v2") if world.endswith("_v2") else f"{world}_v2"
            ok = [*scenarios_in_split("train", suite=v), *scenarios_in_split("validation", suite=v)]
            hint = twin if twin in ok else scenarios_in_split("train", suite=v)[0]
            how = f"give a world of suite v{v} (e.g. --world {hint})"
        else:
            how = f"there is no suite v{v} (valid: {', '.join(f'v{s}' for s in SUITES)})"
        raise ValueError(
            f"{label}: trained on suite v{v} (its {src} records suite version {v}); --world "
            f"{world!r} is a scenario of suite {where}: {how}"
        )
    check_agent_suite(agent, same[0], label)  # the same version of another hash: one line


def _check_n_seeds(n_seeds) -> None:
    """Refuse, in one line, a seed count that gives no paired interval."""
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 2:
        raise ValueError(f"--seeds must be an integer >= 2 (a paired interval), got {n_seeds!r}")


def transfer_rows(
    agent,
    world: str = WORLD,
    n_seeds: int = 20,
    first_seed: int = FIRST_SEED,
    progress: bool = False,
    duration_s: float | None = None,
) -> list[dict[str, Any]]:
    """One row per probe: ``group``, ``probe``, ``contour`` (its spec), the base's and the
    agent's mean contour RMS [m] over the seeds, their ``ratio`` and its paired 95 % bootstrap
    interval ``lo``, ``hi``, and the mean of each episode's largest contour error [m].

    ``agent``: an agent path (as the leaderboard takes it) or an object with ``predict`` and
    ``env_kwargs``, in residual mode; an agent path recording another suite than ``world``'s
    (a v1 agent on the default v2 world) raises ValueError; ``duration_s``: as in
    :func:`probe_scenarios`."""
    from contour_env.learn.agents import run_agent

    _check_n_seeds(n_seeds)
    base = _base_of(agent)
    probes = probe_scenarios(world, duration_s)
    _check_suite(agent, world)
    seeds = list(range(first_seed, first_seed + n_seeds))
    rows = []
    bar = Progress(len(probes), "transfer probes", enabled=progress).start()
    for group, probe, sc in probes:
        ma = run_agent(agent, sc, seeds).result.metrics
        mb = run_agent(base, sc, seeds).result.metrics
        a = np.asarray(ma["contour_rms"], dtype=float)
        b = np.asarray(mb["contour_rms"], dtype=float)
        ratio, lo, hi = relative_ci([a], [b])
        rows.append(
            {
                "group": group,
                "probe": probe,
                "contour": sc.to_dict()["contour"],
                "base_contour_rms_m": float(np.mean(b)),
                "agent_contour_rms_m": float(np.mean(a)),
                "base_contour_max_m": float(np.mean(mb["contour_max"])),
                "agent_contour_max_m": float(np.mean(ma["contour_max"])),
                "ratio": ratio,
                "lo": lo,
                "hi": hi,
            }
        )
        bar.advance()
    bar.stop()
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m contour_env.bench.transfer",
        description="Score residual agents against their base on a fixed family of probe "
        "contours in one training world: does the gain carry beyond the training contours?",
    )
    ap.add_argument("--agent", action="append", required=True, help="an agent (repeatable)")
    ap.add_argument("--world", default=WORLD, help=f"the world to copy (default {WORLD})")
    ap.add_argument("--seeds", type=int, default=20, help="episode seeds per probe (default 20)")
    ap.add_argument(
        "--first-seed", type=int, default=FIRST_SEED, help=f"first seed (default {FIRST_SEED})"
    )
    ap.add_argument("--out", help="also write the rows as JSON to this file")
    ap.add_argument("--force", action="store_true", help="replace an existing --out file")
    args = ap.parse_args(argv)
    out = Path(args.out) if args.out else None
    try:
        if out is not None:
            out_file_check(args.out, args.force)
        if args.first_seed < 0:
            raise ValueError(f"--first-seed must be a non-negative integer, got {args.first_seed}")
        _check_n_seeds(args.seeds)
        probe_scenarios(args.world)  # a bad --world: one line, before any agent runs
        names = {}
        for agent in args.agent:  # every agent checked before the first one's minute of runs
            names[agent] = _name_of(agent)
            _base_of(agent)
            _check_suite(agent, args.world)
        results = []
        for agent in args.agent:
            name = names[agent]
            rows = transfer_rows(agent, args.world, args.seeds, args.first_seed, progress=True)
            contours = {r["probe"]: r.pop("contour") for r in rows}  # once, in "probes"
            results.append({"agent": name, "path": agent, "rows": rows})
            _print(name, args.world, args.seeds, rows)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if out is not None:
        doc = {
            "world": args.world,
            "seeds": args.seeds,
            "first_seed": args.first_seed,
            "command": _command(args),
            "probes": [{"group": g, "probe": p, "contour": contours[p]} for g, p, _ in PROBES],
            "agents": results,
        }
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, json.dumps(doc, indent=1) + "\n")
    return 0


def _name_of(agent: str) -> str:
    from contour_env.learn.agents import load_agent_config

    return str(load_agent_config(agent)["name"])


def _print(name: str, world: str, seeds: int, rows: list[dict[str, Any]]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"{name} / its base on {world}'s world, contour RMS, {seeds} seeds paired")
    for col in ("group", "probe", "base [mm]", "agent [mm]", "ratio", "95 % CI"):
        t.add_column(col, justify="left" if col in ("group", "probe") else "right")
    for r in rows:
        t.add_row(
            r["group"],
            r["probe"],
            f"{1e3 * r['base_contour_rms_m']:.3f}",
            f"{1e3 * r['agent_contour_rms_m']:.3f}",
            f"{r['ratio']:.3f}",
            f"[{r['lo']:.3f}, {r['hi']:.3f}]",
        )
    Console(width=120).print(t)


def _command(args: argparse.Namespace) -> str:
    """The command line that makes the --out file again."""
    parts = ["python -m contour_env.bench.transfer"]
    parts += [f"--agent {a}" for a in args.agent]
    if args.world != WORLD:
        parts.append(f"--world {args.world}")
    if args.seeds != 20:
        parts.append(f"--seeds {args.seeds}")
    if args.first_seed != FIRST_SEED:
        parts.append(f"--first-seed {args.first_seed}")
    parts.append(f"--out {args.out} --force")  # it replaces the file it made
    return " ".join(parts)


if __name__ == "__main__":
    raise SystemExit(main())
