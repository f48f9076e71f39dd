"""A fair classical baseline: black-box search of CCCANTSMC's gains on the train split.

``python train/tune_cccantsmc.py`` runs an Optuna TPE search (the sampler rl-baselines3-zoo
uses) over the gains of CCCANTSMC, scoring each trial on the train split only (the same
score as the leaderboard's headline: the geometric mean over scenarios of the contour RMS
relative to CCCANTSMC with the paper's gains, seeds paired) and writes the best
configuration to ``agents/cccantsmc_tuned.yaml``, which the leaderboard scores as
``CCCANTSMC-tuned``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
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


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python train/tune_cccantsmc.py",
        description="Optuna search of CCCANTSMC's gains on the train split.",
    )
    ap.add_argument("--trials", type=int, default=60, help="number of trials (default 60)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per scenario (default 3)")
    ap.add_argument("--split", default="train", choices=["train", "validation"])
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
    seeds = list(range(args.seeds))
    t0 = time.time()
    baseline = {}
    for name in scenarios:
        sc = get_scenario(name)
        ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)
        baseline[name] = float(
            np.mean(simulate(sc, ctrl, seeds, engine="auto").metrics["contour_rms"])
        )

    def objective(trial):
        v = {}
        for k, (lo, hi, log) in SEARCH_SPACE.items():
            v[k] = trial.suggest_float(k, lo, hi, log=log)
        return score(params_from_trial_values(v), scenarios, seeds, baseline)

    study = optuna.create_study(
        direction="minimize", sampler=optuna.samplers.TPESampler(seed=args.sampler_seed)
    )
    # Trial 0 is the paper's gains, so the result can only match or beat them on this split.
    study.enqueue_trial(
        {
            "c1_scale": 1.0,
            "c2_scale": 1.0,
            "upsilon_scale": 1.0,
            "xi": 10.0,
            "mu": 0.5,
            "kp_c": 500.0,
            "kd_c": 100.0,
        }
    )
    with Progress() as bar:
        task = bar.add_task("tuning CCCANTSMC", total=args.trials)
        study.optimize(
            objective,
            n_trials=args.trials,
            callbacks=[
                lambda s, t: bar.update(task, advance=1, description=f"best {s.best_value:.4f}")
            ],
        )
    best = study.best_trial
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
            "trials": args.trials,
            "split": args.split,
            "scenarios": {n: get_scenario(n).hash for n in scenarios},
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
        f"best score {best.value:.4f} (1.0 = the paper's gains) in {doc['tuning']['wall_time_s']}"
        f" s; wrote {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
