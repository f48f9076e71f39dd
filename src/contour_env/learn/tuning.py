"""Fair classical baselines: black-box search of a law's gains on a suite's train split.

``python train/tune.py --controller CCCANTSMC|PID`` (``train/tune_cccantsmc.py`` is the same with
CCCANTSMC) runs an Optuna TPE search (the sampler rl-baselines3-zoo uses) over the gains of the
law, scoring each trial on the train split only with the leaderboard's headline: the geometric
mean over scenarios of the contour RMS relative to CCCANTSMC with the paper's gains, seeds
paired. It writes the best feasible configuration to the suite's file, which the leaderboard of
that suite scores as ``<LAW>-tuned``: ``agents/v2/cccantsmc_tuned.yaml`` and
``agents/v2/pid_tuned.yaml`` for suite v2 (the default, ``--suite 2``),
``agents/cccantsmc_tuned.yaml`` for v1 (see :mod:`contour_env.control.named`).

Effort constraint: a tuned law may not chatter more than its untuned law (Table 1 gains) on the
train split. Each trial records its chattering ratio, the same paired geometric mean over the
train scenarios of its chattering over the untuned law's (the leaderboard's effort scale), and
the search is constrained, not penalised: each trial sets Optuna's constraint
``trial.set_constraint("chattering", ratio - 1)`` (feasible when <= 0), which the TPE sampler
models (c-TPE), and the file gets the trial of least score among the feasible ones
(:func:`best_feasible`), never an infeasible trial however accurate. The first trial of the worker
that creates the study is the untuned law (ratio exactly 1, feasible), so a feasible trial
always exists.

The study lives in Optuna's RDB storage (``--storage URL``; any SQLAlchemy URL, e.g. a
PostgreSQL or MySQL server, for a database several machines share). Without ``--storage`` it is
a sqlite file beside the output, ``<--out's folder>/tune_<law>.db``, so a run writes only where
``--out`` says; for an output among the shipped tuned files (``agents/``, ``agents/v2/``: the
default ``--out``) it is the repository's git-ignored ``out/tune_<law>.db``, wherever the
command runs from. Several workers may run the command at once against one storage: they join
one study (``--study-name``, default derived from the law, split, scenarios and seeds), each
runs ``--trials`` more trials, and each writes the study's best feasible trial so far. A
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
import time
from pathlib import Path

import numpy as np
import yaml

from contour_env.control.laws import make_controller
from contour_env.control.named import NAMED_CONTROLLER_FILES_BY_SUITE, TUNABLE, tuned_file
from contour_env.engine import simulate
from contour_env.learn.atomic import folder_problem, write_atomic
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import DEFAULT_SUITE_VERSION, get_scenario, get_suite

REPO_ROOT = Path(__file__).resolve().parents[3]
#: The reference of the objective (the leaderboard's headline): CCCANTSMC with Table 1 gains.
REFERENCE = "CCCANTSMC"
#: The constraint, as the output file states it.
CONSTRAINT = (
    "train chattering / the untuned law's (geometric mean over scenarios, seeds paired) <= 1: "
    "Optuna constraint (trial.set_constraint('chattering', ratio - 1); feasible when <= 0), "
    "modelled by the TPE sampler; the best feasible trial is kept"
)


def default_out(controller: str, suite: int) -> Path:
    """Where the tuned configuration of ``controller`` for suite ``suite`` goes."""
    return tuned_file(controller, suite)


def default_storage(controller: str, out: Path | None = None) -> str:
    """The study's sqlite URL when no ``--storage`` is given: ``tune_<law>.db`` beside ``out``,
    so a run writes only where ``--out`` says, whatever the current folder. When ``out`` is
    None or lies in a folder of the shipped tuned files (``agents/``, ``agents/v2/``, where
    the default ``--out`` is), the repository's git-ignored ``out/`` (an absolute path, not
    the current folder's ``out/``)."""
    name = f"tune_{controller.lower()}.db"
    shipped = {default_out(controller, v).parent.resolve() for v in NAMED_CONTROLLER_FILES_BY_SUITE}
    if out is None or Path(out).absolute().parent.resolve() in shipped:
        folder = REPO_ROOT / "out"
    else:
        folder = Path(out).absolute().parent
    return f"sqlite:///{folder / name}"


def _shown_storage(storage: str) -> str:
    """``storage`` as the output file records it: without a password, and a sqlite file
    inside the repository relative to its root (``sqlite:///out/tune_pid.db``), not this
    machine's absolute path."""
    prefix = "sqlite:///"
    if storage.startswith(prefix):
        path = Path(storage[len(prefix) :])
        if path.is_absolute() and path.is_relative_to(REPO_ROOT):
            return prefix + path.relative_to(REPO_ROOT).as_posix()
    return _redact(storage)


#: The paper's gains as searched values: the first trial of the worker that creates a study.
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
#: Suite v1's file was tuned in a narrower box (c1, c2 x 0.25-4, upsilon x 0.1-3, kp_c 0-5e5 and
#: kd_c 0-1e4 uniform); on v2 its best trial sat on four of those edges, so the box was widened
#: (each file records the box it was searched in, ``tuning.searched``).
SEARCH_SPACE = {
    "c1_scale": (0.02, 4.0, True),
    "c2_scale": (0.02, 4.0, True),
    "upsilon_scale": (0.005, 3.0, True),
    "xi": (0.5, 200.0, True),
    "mu": (0.2, 0.9, False),
    "kp_c": (10.0, 5e6, True),
    "kd_c": (1.0, 1e5, True),
}


#: PID: log-uniform multipliers of Table 1's Kp, Ki, Kd (4500, 150, 650; both joints alike,
#: as in Table 1). Ki's range reaches near zero (0.01 x) since a log scale cannot hold 0.
PID_PAPER_VALUES = {"kp_scale": 1.0, "ki_scale": 1.0, "kd_scale": 1.0}
PID_SEARCH_SPACE = {
    "kp_scale": (0.1, 10.0, True),
    "ki_scale": (0.01, 30.0, True),
    "kd_scale": (0.1, 10.0, True),
}
PID_TABLE1 = {"kp": 4500.0, "ki": 150.0, "kd": 650.0}


def search_space(controller: str) -> tuple[dict, dict]:
    """``(SEARCH_SPACE, PAPER_VALUES)`` of a tunable law."""
    if controller == "CCCANTSMC":
        return SEARCH_SPACE, PAPER_VALUES
    if controller == "PID":
        return PID_SEARCH_SPACE, PID_PAPER_VALUES
    raise ValueError(f"--controller {controller!r}: expected one of {', '.join(TUNABLE)}")


def params_from_trial_values(v: dict, controller: str = "CCCANTSMC") -> dict:
    """Controller keyword arguments from the searched values."""
    if controller == "PID":
        return {k: [PID_TABLE1[k] * v[f"{k}_scale"]] * 2 for k in ("kp", "ki", "kd")}
    search_space(controller)
    return {
        "c1": [10.0 * v["c1_scale"], 10.0 * v["c1_scale"]],
        "c2": [10.0 * v["c2_scale"], 13.5 * v["c2_scale"]],
        "upsilon": [50.0 * v["upsilon_scale"], 165.0 * v["upsilon_scale"]],
        "xi": float(v["xi"]),
        "mu": float(v["mu"]),
        "kp_c": float(v["kp_c"]),
        "kd_c": float(v["kd_c"]),
    }


def run_metrics(
    controller: str, params: dict, scenarios: list[str], seeds: list[int], suite: int
) -> dict[str, dict[str, np.ndarray]]:
    """Contour RMS and chattering per scenario and seed: ``{scenario: {metric: array}}``."""
    out = {}
    for name in scenarios:
        sc = get_scenario(name, suite=suite)
        ctrl = make_controller(controller, TwoLinkArm(sc.params), sc.dt, **params)
        m = simulate(sc, ctrl, seeds, engine="auto").metrics
        out[name] = {k: np.asarray(m[k], dtype=float) for k in ("contour_rms", "chattering")}
    return out


def paired_ratio(runs: dict, refs: dict, metric: str) -> float:
    """Geometric mean over scenarios of mean(run) / mean(reference) of ``metric`` (the
    leaderboard's relative scale; inf if a run is not finite)."""
    logs = []
    for name, r in runs.items():
        x = r[metric]
        if not np.all(np.isfinite(x)):
            return float("inf")
        logs.append(np.log(np.mean(x) / np.mean(refs[name][metric])))
    return float(np.exp(np.mean(logs)))


def score(
    params: dict,
    scenarios: list[str],
    seeds: list[int],
    baseline: dict,
    controller: str = "CCCANTSMC",
    untuned: dict | None = None,
    suite: int = DEFAULT_SUITE_VERSION,
) -> float | tuple[float, float]:
    """Geometric mean over scenarios of contour RMS / the paper-gain CCCANTSMC's (paired).

    ``baseline``: the reference's runs (:func:`run_metrics`) or, as before, its mean contour
    RMS per scenario. With ``untuned`` (the untuned law's runs) it returns ``(score,
    chattering ratio)``, the ratio on the same scale against the untuned law. A run that
    diverges scores 1e3 (worse than any finite ratio) and a ratio of 1e3 (infeasible).
    """
    runs = run_metrics(controller, params, scenarios, seeds, suite)
    refs = {
        n: (b if isinstance(b, dict) else {"contour_rms": np.asarray([b])})
        for n, b in baseline.items()
    }
    value = paired_ratio(runs, refs, "contour_rms")
    finite = np.isfinite(value)
    value = value if finite else 1e3
    if untuned is None:
        return value
    chatter = paired_ratio(runs, untuned, "chattering") if finite else float("inf")
    return value, (chatter if np.isfinite(chatter) else 1e3)


def constraint_of(trial) -> tuple[float]:
    """A trial's constraint, (chattering ratio - 1,): feasible when <= 0."""
    return (float(trial.user_attrs.get("chattering_ratio", 1e3)) - 1.0,)


def best_feasible(study):
    """The complete trial of least score whose chattering ratio is <= 1 (None if none)."""
    import optuna

    ok = [
        t
        for t in study.trials
        if t.state == optuna.trial.TrialState.COMPLETE and constraint_of(t)[0] <= 0.0
    ]
    return min(ok, key=lambda t: (t.value, t.number)) if ok else None


def _redact(url: str) -> str:
    """A storage URL without its password (it goes into a committed YAML file)."""
    return re.sub(r"(//[^:/@]+):[^@/]*@", r"\1:***@", url)


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, text)


def _sqlite_parent(storage: str) -> None:
    """Create the folder of a sqlite file URL (SQLAlchemy does not)."""
    prefix = "sqlite:///"
    if storage.startswith(prefix) and storage[len(prefix) :] not in ("", ":memory:"):
        Path(storage[len(prefix) :]).parent.mkdir(parents=True, exist_ok=True)


#: The user attribute prefix of a study's sampler seeds: ``sampler_seed:<k>``, one per worker.
_SEED_ATTR = "sampler_seed:"


def sampler_seeds(study) -> list[int]:
    """The sampler seeds of the workers that joined ``study``, sorted."""
    return sorted(int(k[len(_SEED_ATTR) :]) for k in study.user_attrs if k.startswith(_SEED_ATTR))


def open_study(
    storage: str,
    study_name: str,
    identity: dict,
    sampler_seed: int,
):
    """Create or join the study ``study_name`` in ``storage``; its ``identity`` (law, split,
    scenario hashes, seeds, suite version, constraint) must match the study's, or a ValueError
    says which entry differs. Returns ``(study, created)``: the study, its sampler a TPESampler
    seeded with ``sampler_seed`` (it models the trials' constraints), and whether this call
    created it.
    The worker that creates a study scores the paper's gains as its first trial
    (:func:`_run_trials`); nothing is enqueued, since two workers could both take an enqueued
    trial from an sqlite storage (it has no row lock), run it, and the second one's result
    would be refused ("Cannot tell a COMPLETE trial")."""
    import optuna

    try:
        _sqlite_parent(storage)
    except OSError as exc:  # a file where its folder should be, no permission
        raise ValueError(f"--storage {storage!r}: cannot create its folder: {exc}") from None
    sampler = optuna.samplers.TPESampler(seed=sampler_seed)
    for attempt in range(5):
        try:
            try:
                study = optuna.create_study(
                    storage=storage,
                    study_name=study_name,
                    direction="minimize",
                    sampler=sampler,
                    load_if_exists=False,
                )
                created = True
            except optuna.exceptions.DuplicatedStudyError:
                study = optuna.load_study(study_name=study_name, storage=storage, sampler=sampler)
                created = False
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
    if sampler_seed in sampler_seeds(study):
        print(
            f"note: sampler seed {sampler_seed} already joined study {study_name!r}; a worker "
            "with the same seed repeats the random start-up trials of the other",
            file=sys.stderr,
        )
    else:  # one key per seed: workers that join together each write their own, none lost
        study.set_user_attr(f"{_SEED_ATTR}{sampler_seed}", True)
    return study, created


def _build_parser(controller: str | None) -> argparse.ArgumentParser:
    """The tuner's argument parser (``--controller`` only when ``controller`` is None)."""
    ap = argparse.ArgumentParser(
        prog="python train/tune_cccantsmc.py" if controller else "python train/tune.py",
        description="Optuna search of a law's gains on a suite's train split, its chattering "
        "constrained to the untuned law's.",
    )
    if controller is None:
        ap.add_argument(
            "--controller", default="CCCANTSMC", choices=list(TUNABLE), help="law to tune"
        )
    ap.add_argument("--trials", type=int, default=60, help="number of trials (default 60)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per scenario (default 3)")
    ap.add_argument(
        "--suite", default=str(DEFAULT_SUITE_VERSION), help="suite version: 1 or 2 (default 2)"
    )
    ap.add_argument("--split", default="train", choices=["train", "validation"])
    ap.add_argument("--scenarios", help="comma-separated scenarios of the split (default: all)")
    ap.add_argument(
        "--storage",
        help="Optuna storage URL (SQLAlchemy; default a sqlite file beside --out, "
        "<--out's folder>/tune_<law>.db, or the repository's out/tune_<law>.db for a shipped "
        "tuned file such as the default --out); workers that share it join one study",
    )
    ap.add_argument(
        "--study-name", help="study to create or join (default: from law, split, scenarios, seeds)"
    )
    ap.add_argument("--sampler-seed", type=int, default=0)
    ap.add_argument("--out", help="output YAML (default: the suite's tuned file of the law)")
    ap.add_argument("--force", action="store_true", help="overwrite an existing output file")
    return ap


def _pick_scenarios(args: argparse.Namespace, suite) -> list[str]:
    """The split's scenarios, or those ``--scenarios`` names (ValueError: one not in it, or
    one named twice)."""
    scenarios = [n for n, sp in suite.splits.items() if sp == args.split]
    if args.scenarios is None:
        return scenarios
    picked = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    if not picked:  # '' or ',': it used to tune on the whole split
        raise ValueError(
            f"--scenarios {args.scenarios!r} names no scenario; valid: {', '.join(scenarios)}"
        )
    bad = [s for s in picked if s not in scenarios]
    if bad:
        raise ValueError(
            f"--scenarios {bad[0]!r} is not a scenario of the {args.split} split of suite "
            f"v{suite.version}; valid: {', '.join(scenarios)}"
        )
    twice = next((s for i, s in enumerate(picked) if s in picked[:i]), None)
    if twice:
        raise ValueError(f"--scenarios {twice!r} is named twice; name each scenario once")
    return picked


def _study_identity(law: str, args, suite, scenarios: list[str], space: dict) -> tuple[dict, str]:
    """The study's identity (what its trials score) and its name (``--study-name`` or one
    derived from law, suite, split, scenarios, seeds and a hash of the identity)."""
    identity = {
        "controller": law,
        "split": args.split,
        "scenarios": {n: suite.scenarios[n].hash for n in scenarios},
        "seeds": list(range(args.seeds)),
        "suite_version": suite.version,
        "constraint": "chattering ratio <= 1",
        "space": {k: list(v) for k, v in space.items()},
    }
    study_name = args.study_name or (
        f"{law.lower()}-v{suite.version}-{args.split}-{len(scenarios)}sc-{args.seeds}seeds-"
        + hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:8]
    )
    return identity, study_name


def _run_trials(
    study,
    law: str,
    space: dict,
    scenarios,
    seeds,
    suite_version: int,
    n: int,
    paper_values: dict | None = None,
):
    """Run ``n`` trials of ``study`` (a rich progress bar showing the best feasible score).

    With ``paper_values`` (the worker that created the study passes its law's), the first of
    them is the paper's gains: scored here and added as a finished trial, so the result can only
    match or beat them on this split. It is never a waiting trial that another worker could take
    too (see :func:`open_study`)."""
    import optuna
    from rich.progress import Progress

    worker = f"{platform.node()}:{os.getpid()}"
    reference = run_metrics(REFERENCE, {}, scenarios, seeds, suite_version)
    untuned = (
        reference if law == REFERENCE else run_metrics(law, {}, scenarios, seeds, suite_version)
    )

    def evaluate(values: dict) -> tuple[float, float]:
        params = params_from_trial_values(values, law)
        return score(params, scenarios, seeds, reference, law, untuned, suite_version)

    def objective(trial):
        trial.set_user_attr("worker", worker)
        v = {k: trial.suggest_float(k, lo, hi, log=log) for k, (lo, hi, log) in space.items()}
        value, chatter = evaluate(v)
        trial.set_user_attr("chattering_ratio", chatter)
        trial.set_constraint("chattering", chatter - 1.0)
        return value

    def shown(s, t):
        b = best_feasible(s)
        return f"best feasible {b.value:.4f}" if b else "no feasible trial yet"

    with Progress() as bar:
        task = bar.add_task(f"tuning {law}", total=n)
        if paper_values is not None:
            value, chatter = evaluate(paper_values)
            dists = {
                k: optuna.distributions.FloatDistribution(lo, hi, log=log)
                for k, (lo, hi, log) in space.items()
            }
            study.add_trial(
                optuna.trial.create_trial(
                    params=dict(paper_values),
                    distributions=dists,
                    value=value,
                    user_attrs={"worker": worker, "chattering_ratio": chatter},
                    constraints={"chattering": chatter - 1.0},
                )
            )
            n -= 1
            bar.update(task, advance=1, description=shown(study, None))
        if n > 0:
            study.optimize(
                objective,
                n_trials=n,
                callbacks=[lambda s, t: bar.update(task, advance=1, description=shown(s, t))],
            )


def _tuned_doc(law, best, done, infeasible, space, identity, study_name, storage, args, t0):
    """The output file's content: the best feasible trial's gains and how they were found."""
    import optuna

    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True
    ).stdout.strip()
    return {
        "name": f"{law}-tuned",
        "controller": law,
        "params": params_from_trial_values(best.params, law),
        "tuning": {
            "objective": "geometric mean over scenarios of contour RMS / CCCANTSMC (paper gains)",
            "constraint": CONSTRAINT,
            "best_value": float(best.value),
            "chattering_ratio": float(best.user_attrs["chattering_ratio"]),
            "searched": {
                k: [lo, hi, "log" if log else "uniform"] for k, (lo, hi, log) in space.items()
            },
            "best_values": {k: float(x) for k, x in best.params.items()},
            "trials": len(done),
            "trials_infeasible": int(infeasible),
            "trials_this_worker": args.trials,
            "best_trial": best.number,
            "study": study_name,
            "storage": _shown_storage(storage),
            "split": args.split,
            "scenarios": identity["scenarios"],
            "suite_version": identity["suite_version"],
            "seeds": identity["seeds"],
            "sampler": f"optuna TPESampler(seed={args.sampler_seed}; constrained), "
            f"optuna {optuna.__version__}",
            "wall_time_s": round(time.time() - t0, 1),
            "git_commit": commit,
            "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        },
    }


def main(argv: list[str] | None = None, controller: str | None = None) -> int:
    """The tuner's command line; ``controller`` fixes the law (``train/tune_cccantsmc.py``),
    otherwise ``--controller`` picks it (default CCCANTSMC)."""
    args = _build_parser(controller).parse_args(argv)
    law = controller or args.controller
    try:
        suite = get_suite(args.suite)
    except ValueError as exc:
        print(f"error: --suite: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else default_out(law, suite.version)
    storage = args.storage or default_storage(law, out)
    # Every check before the study is opened or a trial run: a bad input loses no work.
    if out.is_dir():
        print(f"error: --out {out} is a folder; expected the YAML file to write", file=sys.stderr)
        return 2
    problem = folder_problem(out.parent)
    if problem is not None:
        print(f"error: --out {out}: {problem}", file=sys.stderr)
        return 2
    if out.exists() and not args.force:
        print(f"error: {out} exists; pass --force to overwrite it", file=sys.stderr)
        return 2
    for flag, n in (("--trials", args.trials), ("--seeds", args.seeds)):
        if n < 1:
            print(f"error: {flag} must be >= 1, got {n}", file=sys.stderr)
            return 2
    if not 0 <= args.sampler_seed <= 2**32 - 1:
        print(
            f"error: --sampler-seed must be in [0, 2**32 - 1], got {args.sampler_seed}",
            file=sys.stderr,
        )
        return 2
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space, paper_values = search_space(law)
    try:
        scenarios = _pick_scenarios(args, suite)
        identity, study_name = _study_identity(law, args, suite, scenarios, space)
        study, created = open_study(storage, study_name, identity, args.sampler_seed)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    t0 = time.time()
    _run_trials(
        study,
        law,
        space,
        scenarios,
        identity["seeds"],
        suite.version,
        args.trials,
        paper_values if created else None,
    )
    best = best_feasible(study)  # over every worker's trials
    if best is None:  # only if the paper-gain trial (the untuned law) failed
        print("error: no feasible trial in the study", file=sys.stderr)
        return 1
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    infeasible = sum(constraint_of(t)[0] > 0 for t in done)
    doc = _tuned_doc(law, best, done, infeasible, space, identity, study_name, storage, args, t0)
    _write_atomic(out, yaml.safe_dump(doc, sort_keys=False))
    print(
        f"best feasible score {best.value:.4f} (1.0 = CCCANTSMC's paper gains), chattering "
        f"{doc['tuning']['chattering_ratio']:.4f} x untuned {law}, of {len(done)} trials "
        f"({infeasible} infeasible) in study {study_name!r}; this worker: {args.trials} trials "
        f"in {doc['tuning']['wall_time_s']} s; wrote {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
