"""Validate a finished run's checkpoints again, on more episode seeds.

During training the validator scores a model on a few seeds per validation scenario (3 in the
shipped commands, from 10000), every ``--eval-freq`` steps, and ``best_model.zip`` is the best
of those evaluations under the run's ``--select`` rule. Both are noisy: three seeds of a
scenario whose contour RMS varies twofold from seed to seed, and only the models that happened
to be evaluated. This scores every checkpoint the run saved (``--checkpoint-freq``; or every
``--every``-th) and the run's own ``best_model.zip`` with the same validator, on ``--seeds``
other seeds (default 30, from 20000: apart from the training validator's and the leaderboard's
0..49), and applies the run's own selection rule (its ``--select``, ``--harm-tol`` and
``--chattering-tol``) to them, the training's choice among the candidates. Validation
scenarios only: nothing of the test split is run.

    python -m contour_env.learn.revalidate RUN_DIR [--seeds 30] [--every 1] [--write-model]
        [--guard-shapes N [--guard-shape-seed 1] [--guard-seeds 10]]

``--guard-shapes N`` adds a harm guard beyond the validation scenarios: N generated contours
(:func:`contour_env.learn.shapes.guard_scenarios`, round-robin on the run's train scenarios'
worlds, from ``--guard-shape-seed``, default 1, so apart from ``--shapes``' default 0), each
run on ``--guard-seeds`` seeds (default 10, from the validation seeds' first) against the base
alone. They count in the selection's worst scenario over the base, and nowhere else: the
score stays the validation scenarios', so a run trained with ``--select score`` refuses them.
(Polygons of 3-8 corners and ellipses in the faulted train worlds: the validation split has
one square and circles, so a model that harms sharp corners elsewhere passes its no-harm
rule.)

prints the choice beside the training's, and writes ``RUN_DIR/revalidation.json``
(atomically; every model's score, worst scenario over the base and chattering over the base).
``--write-model`` also copies the chosen checkpoint to ``RUN_DIR/revalidated_model.zip``,
which ``train.py --export RUN_DIR AGENT_DIR --export-model revalidated`` ships (described by
``revalidation.json``'s choice). An existing ``revalidation.json`` or ``revalidated_model.zip``
is replaced only with ``--force``, and a ``revalidated_model.zip`` only together with the
``revalidation.json`` that describes it (``--write-model --force``). These checks, and those
of the options and the run's config.yaml, come before any model is scored (a checkpoint that
cannot be loaded is named when its turn comes); an interrupted revalidation writes nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from contour_env.learn.atomic import write_atomic
from contour_env.learn.errors import UsageError
from contour_env.learn.runs import selection_key
from contour_env.learn.shapes import GUARD_SHAPE_SEED
from contour_env.model.scenarios import MAX_SEEDS

__all__ = ["OUT_FILE", "MODEL_FILE", "revalidate", "choose", "main"]

#: What a revalidation writes in the run folder.
OUT_FILE = "revalidation.json"
MODEL_FILE = "revalidated_model.zip"
FIRST_SEED = 20000
GUARD_SEEDS = 10
_GUARD_KEYS = ("guard_harm", "guard_harm_scenario", "guard_per_scenario")
_STEPS = re.compile(r"model_(\d+)_steps\.zip")


def _config(run: Path) -> dict[str, Any]:
    """The run's config.yaml, with the keys a revalidation reads checked (one line each)."""
    from contour_env.learn.algos import algo_class

    cfg_file = run / "config.yaml"
    if run.exists() and not run.is_dir():
        raise UsageError(
            f"{str(run)!r} is a file, not a run folder; give the run folder it lies in "
            f"({str(run.parent)!r}?)"
        )
    if not run.is_dir():
        raise UsageError(f"run folder {str(run)!r} does not exist")
    if not cfg_file.is_file():
        raise UsageError(f"{str(run)!r} is not a run folder: it has no config.yaml")
    try:
        cfg = yaml.safe_load(cfg_file.read_text())
    except yaml.YAMLError as exc:
        msg = " ".join(str(exc).split())
        raise UsageError(f"{str(cfg_file)!r} is not valid YAML: {msg}") from None
    if cfg is None:
        cfg = {}
    if not isinstance(cfg, dict):
        raise UsageError(
            f"{str(cfg_file)!r} is not a mapping (got {type(cfg).__name__}); expected the config "
            "train/train.py writes"
        )
    for key in ("cli", "best", "shapes"):
        if cfg.get(key) is not None and not isinstance(cfg[key], dict):
            kind = type(cfg[key]).__name__
            raise UsageError(f"{str(cfg_file)!r}: its {key} is not a mapping (got {kind})")
    if cfg.get("normalize"):
        raise UsageError(
            f"{str(run)!r} normalises its observations; its checkpoints keep no statistics of "
            "their own, so they cannot be validated apart"
        )
    if not cfg.get("validation_scenarios"):
        raise UsageError(f"{str(run)!r}: its config.yaml names no validation scenarios")
    for key in ("validation_scenarios", "train_scenarios"):
        listed = cfg.get(key) or []
        if not isinstance(listed, list) or not all(
            isinstance(v, dict) and isinstance(v.get("name"), str) for v in listed
        ):
            raise UsageError(
                f"{str(cfg_file)!r}: its {key} is not a list of mappings with a name each"
            )
    if "env_kwargs" not in cfg:
        raise UsageError(f"{str(cfg_file)!r} has no env_kwargs (the env's settings)")
    if not isinstance(cfg["env_kwargs"], dict):
        kind = type(cfg["env_kwargs"]).__name__
        raise UsageError(f"{str(cfg_file)!r}: its env_kwargs is not a mapping (got {kind})")
    if not isinstance(cfg.get("algo"), str):
        raise UsageError(
            f"{str(cfg_file)!r}: its algo is {cfg.get('algo')!r}; expected the algorithm's name"
        )
    try:
        algo_class(cfg["algo"])
    except UsageError as exc:
        raise UsageError(f"{str(cfg_file)!r}: {exc}") from None
    return cfg


def _models(run: Path, every: int) -> list[tuple[str, int | None]]:
    """(file name relative to the run, timesteps) of the checkpoints, every ``every``-th, the
    last always, then best_model.zip (timesteps from the config, None if unknown)."""
    found = []
    for p in (run / "checkpoints").glob("model_*_steps.zip"):
        m = _STEPS.fullmatch(p.name)
        if m and p.is_file():
            found.append((f"checkpoints/{p.name}", int(m.group(1))))
    if not found:
        raise UsageError(
            f"{str(run)!r} saved no checkpoints (checkpoints/model_<steps>_steps.zip); train "
            "with --checkpoint-freq > 0"
        )
    found.sort(key=lambda x: x[1])
    picked = found[::every]
    if picked[-1] != found[-1]:
        picked.append(found[-1])
    return picked


def _guard(cfg: dict[str, Any], run: Path, n: int, seed: int) -> dict[str, Any]:
    """The run's guard: ``n`` generated contours on its train scenarios' worlds."""
    from contour_env.learn.shapes import check_guard_seed, guard_scenarios
    from contour_env.model.scenarios import get_scenario

    if not n:
        return {}
    select = (cfg.get("cli") or {}).get("select", "score")
    if select != "no-harm":  # the guard counts only in the harm rule's worst scenario
        raise UsageError(
            f"--guard-shapes {n}: {str(run)!r} selects by --select {select}, which reads no "
            "harm, so the guard contours would change nothing: use it with a run trained "
            "with --select no-harm"
        )
    shape_seed = int((cfg.get("cli") or {}).get("shape_seed", 0)) if cfg.get("shapes") else None
    try:
        check_guard_seed(seed, shape_seed, f"{str(run)!r} trained on")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    made = {d.get("name") for d in (cfg.get("shapes") or {}).get("scenarios") or []}
    train = [t["name"] for t in cfg.get("train_scenarios") or [] if t["name"] not in made]
    if not train:
        raise UsageError(f"{str(run)!r}: its config.yaml names no train scenarios of the suite")
    bases = [get_scenario(t) for t in train]
    return guard_scenarios(bases, n, seed)


def choose(rows: Sequence[dict[str, Any]], select: str, harm_tol: float, chattering_tol):
    """The row the run's rule picks, in training's order (:func:`learn.runs.selection_key`):
    the lowest score; with ``select == "no-harm"``, among the rows within ``harm_tol`` (and
    ``chattering_tol``, if given) of the base, else the one that misses by the least."""
    return min(rows, key=lambda r: selection_key(r, select, harm_tol, chattering_tol))


def revalidate(
    run_dir: str | Path,
    n_seeds: int = 30,
    first_seed: int = FIRST_SEED,
    every: int = 1,
    progress: bool = False,
    guard_shapes: int = 0,
    guard_shape_seed: int = GUARD_SHAPE_SEED,
    guard_seeds: int = GUARD_SEEDS,
) -> dict[str, Any]:
    """Score the run's checkpoints and its best_model.zip on ``n_seeds`` validation seeds from
    ``first_seed``, with ``guard_shapes`` generated contours guarding against harm on
    ``guard_seeds`` seeds; return the document ``revalidation.json`` holds (see the module
    doc)."""
    from contour_env.learn.algos import algo_class
    from contour_env.learn.validation import Validator, base_law
    from contour_env.learn.vec import engines_for

    run = Path(run_dir)
    for name, v, low in (
        ("--seeds", n_seeds, 1),
        ("--first-seed", first_seed, 0),
        ("--every", every, 1),
        ("--guard-shapes", guard_shapes, 0),
        ("--guard-shape-seed", guard_shape_seed, 0),
        ("--guard-seeds", guard_seeds, 1),
    ):
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise UsageError(f"{name} must be an integer >= {low}, got {v!r}")
    for name, v in (("--seeds", n_seeds), ("--guard-seeds", guard_seeds)):
        if v > MAX_SEEDS:  # the episodes of every seed are held at once
            raise UsageError(f"{name} must be at most {MAX_SEEDS}, got {v}")
    cfg = _config(run)
    guard = _guard(cfg, run, guard_shapes, guard_shape_seed)
    models = _models(run, every)
    cli = cfg.get("cli") or {}
    kw = cfg["env_kwargs"]
    val = [v["name"] for v in cfg["validation_scenarios"]]
    engines = engines_for(val + list(guard.values()), kw, cli.get("eval_engine", "fast"))
    cls = algo_class(cfg["algo"])
    if (run / "best_model.zip").is_file():
        models.append(("best_model.zip", (cfg.get("best") or {}).get("timesteps")))
    seeds = list(range(first_seed, first_seed + n_seeds))
    t0 = time.perf_counter()
    validator = Validator(
        val,
        seeds,
        kw,
        engines,
        base=base_law(kw),
        guard=list(guard.values()),
        guard_seeds=list(range(first_seed, first_seed + guard_seeds)),
    )
    rows = []
    for rel, steps in models:
        try:
            model = cls.load(run / rel, device="cpu")
        except Exception as exc:  # a truncated or foreign file: name it, in one line
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise UsageError(
                f"{str(run / rel)!r} cannot be loaded as a {cfg['algo']} model: {msg}"
            ) from None
        ev = validator.evaluate(model)
        rows.append(
            {
                "model": rel,
                "timesteps": steps,
                "score": ev["score"],
                "harm": ev["harm"],
                "harm_scenario": ev["harm_scenario"],
                "chattering": ev["chattering"],
                **{k: ev[k] for k in _GUARD_KEYS if k in ev},
            }
        )
        if progress:  # one plain line a model (bench.runtime.Progress is a room above)
            done = len(rows)
            print(
                f"revalidating: {done}/{len(models)} models, {time.perf_counter() - t0:.0f} s",
                file=sys.stderr,
                flush=True,
            )
    select = cli.get("select", "score")
    harm_tol = float(cli.get("harm_tol", 0.05))
    chat_tol = cli.get("chattering_tol")
    chat_tol = None if chat_tol is None else float(chat_tol)
    chosen = choose(rows, select, harm_tol, chat_tol)  # the training's choice a candidate too
    training = next((r for r in rows if r["model"] == "best_model.zip"), None)
    return {
        "run": str(run),
        "seeds": n_seeds,
        "first_seed": first_seed,
        "every": every,
        "validation_scenarios": val,
        "guard": {
            "shapes": guard_shapes,
            "shape_seed": guard_shape_seed,
            "seeds": guard_seeds,
            "scenarios": {n: sc.to_dict() for n, sc in guard.items()},
        }
        if guard
        else None,
        "select": select,
        "harm_tol": harm_tol,
        "chattering_tol": chat_tol,
        "seconds": round(time.perf_counter() - t0, 1),
        "choice": chosen,
        "training_choice": training,
        "models": rows,
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m contour_env.learn.revalidate",
        description="Validate a run's checkpoints again on more seeds and apply its selection "
        "rule (validation scenarios only).",
    )
    ap.add_argument("run_dir", help="a run folder of train/train.py")
    ap.add_argument("--seeds", type=int, default=30, help="seeds per scenario (default 30)")
    ap.add_argument(
        "--first-seed", type=int, default=FIRST_SEED, help=f"first seed (default {FIRST_SEED})"
    )
    ap.add_argument("--every", type=int, default=1, help="every k-th checkpoint (default 1)")
    ap.add_argument(
        "--write-model", action="store_true", help=f"copy the choice to RUN_DIR/{MODEL_FILE}"
    )
    ap.add_argument(
        "--guard-shapes",
        type=int,
        default=0,
        help="generated contours on the train worlds that guard against harm (default 0)",
    )
    ap.add_argument(
        "--guard-shape-seed",
        type=int,
        default=None,
        help=f"with --guard-shapes: their draw's seed (default {GUARD_SHAPE_SEED})",
    )
    ap.add_argument(
        "--guard-seeds",
        type=int,
        default=None,
        help=f"with --guard-shapes: episode seeds per guard contour (default {GUARD_SEEDS})",
    )
    ap.add_argument(
        "--force", action="store_true", help=f"replace an existing {OUT_FILE} (and {MODEL_FILE})"
    )
    args = ap.parse_args(argv)
    run = Path(args.run_dir)
    try:
        for flag in ("guard_shape_seed", "guard_seeds"):
            if getattr(args, flag) is not None and not args.guard_shapes:
                value = getattr(args, flag)
                raise UsageError(f"--{flag.replace('_', '-')} {value} needs --guard-shapes N")
        if args.guard_shape_seed is None:
            args.guard_shape_seed = GUARD_SHAPE_SEED
        if args.guard_seeds is None:
            args.guard_seeds = GUARD_SEEDS
        if (run / OUT_FILE).exists() and not args.force:
            raise UsageError(f"{str(run / OUT_FILE)!r} exists; give --force to replace it")
        if (run / MODEL_FILE).exists() and not args.write_model:
            raise UsageError(
                f"{str(run / MODEL_FILE)!r} is an earlier revalidation's choice, which the new "
                f"{OUT_FILE} would not describe; give --write-model --force to replace both, "
                "or move it away"
            )
        if (run / MODEL_FILE).exists() and not args.force:
            raise UsageError(f"{str(run / MODEL_FILE)!r} exists; give --force to replace it")
        doc = revalidate(
            run,
            args.seeds,
            args.first_seed,
            args.every,
            progress=True,
            guard_shapes=args.guard_shapes,
            guard_shape_seed=args.guard_shape_seed,
            guard_seeds=args.guard_seeds,
        )
    except (UsageError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"error: interrupted; nothing written in {str(run)!r}", file=sys.stderr)
        return 130
    parts = [f"python -m contour_env.learn.revalidate {args.run_dir}"]
    defaults = (("seeds", 30), ("first_seed", FIRST_SEED), ("every", 1), ("guard_shapes", 0))
    if args.guard_shapes:
        defaults += (("guard_shape_seed", GUARD_SHAPE_SEED), ("guard_seeds", GUARD_SEEDS))
    for flag, default in defaults:
        if getattr(args, flag) != default:
            parts.append(f"--{flag.replace('_', '-')} {getattr(args, flag)}")
    doc["command"] = " ".join(parts + (["--write-model"] if args.write_model else []))
    write_atomic(run / OUT_FILE, json.dumps(doc, indent=1) + "\n")
    if args.write_model:
        chosen = run / doc["choice"]["model"]
        write_atomic(run / MODEL_FILE, lambda tmp: shutil.copyfile(chosen, tmp))
    _print(doc)
    return 0


def _fmt(r: dict[str, Any] | None) -> str:
    if r is None:
        return "none"
    steps = "?" if r["timesteps"] is None else f"{r['timesteps']:,}"
    harm = f"worst scenario / base {r['harm']:.3f} ({r['harm_scenario']})"
    chat = f"chattering / base {r['chattering']:.3f}"
    guard = ""
    if "guard_harm" in r:
        guard = f", guard's worst / base {r['guard_harm']:.3f} ({r['guard_harm_scenario']})"
    return f"{r['model']} at {steps} steps: score {r['score']:.4f}, {harm}, {chat}{guard}"


def _print(doc: dict[str, Any]) -> None:
    n = len(doc["models"])
    print(
        f"{n} models on {len(doc['validation_scenarios'])} validation scenarios x "
        f"{doc['seeds']} seeds from {doc['first_seed']} ({doc['seconds']} s), rule "
        f"--select {doc['select']}"
    )
    if doc.get("guard"):
        g = doc["guard"]
        print(
            f"  guard: {g['shapes']} generated contours (seed {g['shape_seed']}) x "
            f"{g['seeds']} seeds, in the worst scenario over the base"
        )
    print(f"  choice:   {_fmt(doc['choice'])}")
    print(f"  training: {_fmt(doc['training_choice'])}")
    best, train = doc["choice"], doc["training_choice"]
    if train is not None and math.isfinite(train["score"]) and train["score"] > 0:
        print(f"  choice / training's choice: {best['score'] / train['score']:.4f}")
    print(f"wrote {Path(doc['run']) / OUT_FILE}")


if __name__ == "__main__":
    raise SystemExit(main())
