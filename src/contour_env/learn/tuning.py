"""A fair classical baseline: black-box search of CCCANTSMC's gains on the train split.

``python train/tune_cccantsmc.py`` runs an Optuna TPE search (the sampler rl-baselines3-zoo
uses) over the gains of CCCANTSMC, scoring each trial on the train split only (the same
score as the leaderboard's headline: the geometric mean over scenarios of the contour RMS
relative to CCCANTSMC with the paper's gains, seeds paired) and writes the best
configuration to ``agents/cccantsmc_tuned.yaml``, which the leaderboard scores as
``CCCANTSMC-tuned``.

The study lives in Optuna's RDB storage (``--storage URL``; default a sqlite file,
``sqlite:///out/tune_cccantsmc.db``; any SQLAlchemy URL, e.g. a PostgreSQL or MySQL server, for
a database several machines share). Several workers may run the command at once against one
storage: they join one study (``--study-name``, default derived from the split, scenarios and
seeds), each runs ``--trials`` more trials, and each writes the study's best trial so far. A
stopped worker resumes the same way. Give each worker its own ``--sampler-seed``: workers with
the same seed draw the same random start-up trials.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from contour_env.control.laws import make_controller
from contour_env.engine import simulate
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import SUITE_VERSION, get_scenario, scenarios_in_split

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_OUT = REPO_ROOT / "agents" / "cccantsmc_tuned.yaml"
DEFAULT_STORAGE = "sqlite:///out/tune_cccantsmc.db"

#: The paper's gains as searched values: the study's first trial (enqueued once per study).
PAPER_VALUES = {
    "c1_scale": 1.0,
    "c2_scale": 1.0,
    "upsilon_scale": 1.0,
    "xi": 10.0,
    "mu": 0.5,
    "kp_c": 500.0,
    "kd_c": 100.0,
}

#: name -> (low, high, log scale). Multipliers of Table 1 for the vectors, absolute otherwise.
SEARCH_SPACE = {
    "c1_scale": (0.25, 4.0, True),
    "c2_scale": (0.25, 4.0, True),
    "upsilon_scale": (0.1, 3.0, True),
    "xi": (0.5, 200.0, True),
    "mu": (0.2, 0.9, False),
    "kp_c": (0.0, 5e5, False),
    "kd_c": (0.0, 1e4, False),
}


def params_from_trial_values(v: dict) -> dict:
    """Controller keyword arguments from the searched values."""
    return {
        "c1": [10.0 * v["c1_scale"], 10.0 * v["c1_scale"]],
        "c2": [10.0 * v["c2_scale"], 13.5 * v["c2_scale"]],
        "upsilon": [50.0 * v["upsilon_scale"], 165.0 * v["upsilon_scale"]],
        "xi": float(v["xi"]),
        "mu": float(v["mu"]),
        "kp_c": float(v["kp_c"]),
        "kd_c": float(v["kd_c"]),
    }


def score(params: dict, scenarios: list[str], seeds: list[int], baseline: dict) -> float:
    """Geometric mean over scenarios of contour RMS / the paper-gain CCCANTSMC's (paired)."""
    logs = []
    for name in scenarios:
        sc = get_scenario(name)
        ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt, **params)
        r = simulate(sc, ctrl, seeds, engine="auto").metrics["contour_rms"]
        if not np.all(np.isfinite(r)):
            return 1e3  # diverged: worse than any finite ratio
        logs.append(np.log(np.mean(r) / baseline[name]))
    return float(np.exp(np.mean(logs)))


def _redact(url: str) -> str:
    """A storage URL without its password (it goes into a committed YAML file)."""
    return re.sub(r"(//[^:/@]+):[^@/]*@", r"\1:***@", url)


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def _sqlite_parent(storage: str) -> None:
    """Create the folder of a sqlite file URL (SQLAlchemy does not)."""
    prefix = "sqlite:///"
    if storage.startswith(prefix) and storage[len(prefix) :] not in ("", ":memory:"):
        Path(storage[len(prefix) :]).parent.mkdir(parents=True, exist_ok=True)


def open_study(storage: str, study_name: str, identity: dict, sampler_seed: int):
    """Create or join the study ``study_name`` in ``storage``; its ``identity`` (split,
    scenario hashes, seeds, suite version) must match the study's, or a ValueError says which
    entry differs. Returns the study, its sampler a TPESampler seeded with ``sampler_seed``."""
    import optuna

    _sqlite_parent(storage)
    for attempt in range(5):
        try:
            study = optuna.create_study(
                storage=storage,
                study_name=study_name,
                direction="minimize",
                sampler=optuna.samplers.TPESampler(seed=sampler_seed),
                load_if_exists=True,
            )
            break
        except (ImportError, ValueError, optuna.exceptions.OptunaError) as exc:
            raise ValueError(f"--storage {storage!r}: {str(exc).splitlines()[0]}") from None
        except Exception as exc:  # sqlalchemy's errors: a bad URL, an unreachable server
            if type(exc).__module__.split(".")[0] != "sqlalchemy":
                raise
            # Workers that start together race to create the schema or the study: the loser
            # gets an IntegrityError or "table ... already exists" and finds both there when
            # it tries again.
            racing = type(exc).__name__ == "IntegrityError" or "already exists" in str(exc)
            if not racing or attempt == 4:
                raise ValueError(f"--storage {storage!r}: {str(exc).splitlines()[0]}") from None
            time.sleep(0.5 * (attempt + 1))
    attrs = study.user_attrs
    if "identity" not in attrs:
        study.set_user_attr("identity", identity)
    elif attrs["identity"] != identity:
        old = attrs["identity"]
        diff = next(k for k in sorted(set(old) | set(identity)) if old.get(k) != identity.get(k))
        raise ValueError(
            f"study {study_name!r} in {storage} scores another objective ({diff}: "
            f"{old.get(diff)!r}, here {identity.get(diff)!r}); pass another --study-name"
        )
    seeds_used = list(attrs.get("sampler_seeds", []))
    if sampler_seed in seeds_used:
        print(
            f"note: sampler seed {sampler_seed} already joined study {study_name!r}; a worker "
            "with the same seed repeats the random start-up trials of the other",
            file=sys.stderr,
        )
    else:
        study.set_user_attr("sampler_seeds", [*seeds_used, sampler_seed])
    # Trial 0 is the paper's gains, so the result can only match or beat them on this split.
    study.enqueue_trial(PAPER_VALUES, skip_if_exists=True)
    return study


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python train/tune_cccantsmc.py",
        description="Optuna search of CCCANTSMC's gains on the train split.",
    )
    ap.add_argument("--trials", type=int, default=60, help="number of trials (default 60)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per scenario (default 3)")
    ap.add_argument("--split", default="train", choices=["train", "validation"])
    ap.add_argument("--scenarios", help="comma-separated scenarios of the split (default: all)")
    ap.add_argument(
        "--storage",
        default=DEFAULT_STORAGE,
        help=f"Optuna storage URL (SQLAlchemy; default {DEFAULT_STORAGE}); workers that "
        "share it join one study",
    )
    ap.add_argument(
        "--study-name", help="study to create or join (default: from split, scenarios, seeds)"
    )
    ap.add_argument("--sampler-seed", type=int, default=0)
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="output YAML")
    ap.add_argument("--force", action="store_true", help="overwrite an existing output file")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.exists() and not args.force:
        print(f"error: {out} exists; pass --force to overwrite it", file=sys.stderr)
        return 2
    if args.trials < 1 or args.seeds < 1:
        print("error: --trials and --seeds must be >= 1", file=sys.stderr)
        return 2
    import optuna
    from rich.progress import Progress

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    scenarios = scenarios_in_split(args.split)
    if args.scenarios:
        picked = [s.strip() for s in args.scenarios.split(",") if s.strip()]
        bad = [s for s in picked if s not in scenarios]
        if bad or not picked:
            print(
                f"error: --scenarios {bad[0] if bad else args.scenarios!r} is not a scenario of "
                f"the {args.split} split; valid: {', '.join(scenarios)}",
                file=sys.stderr,
            )
            return 2
        scenarios = picked
    seeds = list(range(args.seeds))
    hashes = {n: get_scenario(n).hash for n in scenarios}
    identity = {
        "split": args.split,
        "scenarios": hashes,
        "seeds": seeds,
        "suite_version": SUITE_VERSION,
    }
    study_name = args.study_name or (
        f"cccantsmc-{args.split}-{len(scenarios)}sc-{args.seeds}seeds-"
        + hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:8]
    )
    try:
        study = open_study(args.storage, study_name, identity, args.sampler_seed)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    worker = f"{platform.node()}:{os.getpid()}"
    t0 = time.time()
    baseline = {}
    for name in scenarios:
        sc = get_scenario(name)
        ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)
        baseline[name] = float(
            np.mean(simulate(sc, ctrl, seeds, engine="auto").metrics["contour_rms"])
        )

    def objective(trial):
        trial.set_user_attr("worker", worker)
        v = {}
        for k, (lo, hi, log) in SEARCH_SPACE.items():
            v[k] = trial.suggest_float(k, lo, hi, log=log)
        return score(params_from_trial_values(v), scenarios, seeds, baseline)

    with Progress() as bar:
        task = bar.add_task("tuning CCCANTSMC", total=args.trials)
        study.optimize(
            objective,
            n_trials=args.trials,
            callbacks=[
                lambda s, t: bar.update(task, advance=1, description=f"best {s.best_value:.4f}")
            ],
        )
    best = study.best_trial  # over every worker's trials
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    params = params_from_trial_values(best.params)
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True
    ).stdout.strip()
    doc = {
        "name": "CCCANTSMC-tuned",
        "controller": "CCCANTSMC",
        "params": params,
        "tuning": {
            "objective": "geometric mean over scenarios of contour RMS / CCCANTSMC (paper gains)",
            "best_value": float(best.value),
            "trials": len(done),
            "trials_this_worker": args.trials,
            "best_trial": best.number,
            "study": study_name,
            "storage": _redact(args.storage),
            "split": args.split,
            "scenarios": hashes,
            "suite_version": SUITE_VERSION,
            "seeds": seeds,
            "sampler": f"optuna TPESampler(seed={args.sampler_seed}), optuna {optuna.__version__}",
            "wall_time_s": round(time.time() - t0, 1),
            "git_commit": commit,
            "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        },
    }
    _write_atomic(out, yaml.safe_dump(doc, sort_keys=False))
    print(
        f"best score {best.value:.4f} (1.0 = the paper's gains) of {len(done)} trials in study "
        f"{study_name!r}; this worker: {args.trials} trials in {doc['tuning']['wall_time_s']} s;"
        f" wrote {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
