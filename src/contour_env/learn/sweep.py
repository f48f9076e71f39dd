"""Training sweeps on Ray Tune (``python train/sweep.py SWEEP.yaml``; needs ``[distributed]``).

A sweep file names algorithms, action modes, train.py options, env kwargs, hyperparameters
(grids, or Optuna search spaces), seeds and a time budget per trial. Every trial is one
:func:`contour_env.learn.training.train_one` (one train.py run, one seed) as a Ray Tune trial,
writing its run folder exactly as ``train/train.py`` does, under
``OUT/<sweep name>/runs/<name>_<config hash>_seed<k>/`` (``config.yaml`` there records the
equivalent ``train/train.py`` command line), plus ``trial.json`` (the trial's id, searched
values and status: done, pruned or error). Each validation is reported to Tune
(``val_score``, ``best_val_score``: the leaderboard's relative contour RMS, lower is better;
``timesteps``); with ``pruning`` set, Tune's ASHA scheduler stops trials whose best validation
score lags at its rungs. A stopped trial ends as train.py ends on its ``--max-minutes``
limit: final model, final validation, ``config.yaml`` status done, so every trial leaves a
folder the leaderboard can score.

Ray: ``ray.init()`` (a local instance; ``--num-cpus`` for its size; its workers at normal
priority, ``RAY_worker_niceness=0``, not Ray's 15) unless ``--address`` names a running
cluster. On a cluster, OUT must be a folder every node sees at the same path
(a shared file system): trials write their run folders there. ``--resume`` continues a
stopped sweep with Tune's experiment restore: finished trials are kept, unfinished ones
start again (their folders replaced). At the end the command prints the trials by best
validation score (also written to ``OUT/<name>/sweep_results.csv`` and ``.json``; every
expected trial, those that did not run included), and ``--export-best AGENT_DIR`` writes the
best trial's best model as a safe agent folder (as ``train/train.py --export`` does). The exit
status is 0 when every trial finished, 1 when one errored or did not run (an interrupted
sweep), 2 on bad input. ``--resume`` takes the sweep file the sweep started with (its copy
``OUT/<name>/sweep.yaml``) and refuses another.

Sweep file schema (YAML; see ``train/sweep_example.yaml``)::

    name: residual_lr           # letters, digits, _ . + - (not . or ..); its folder name
    algo: ppo                   # or a list: a grid dimension
    mode: residual              # or a list
    seeds: [0, 1]               # every configuration runs once per seed
    budget: {minutes: 2, timesteps: 1000000}   # --max-minutes and --timesteps per trial
    options:                    # train.py options for every trial, names without the dashes
      scenarios: [tri_nominal_v2]
      eval_freq: 4096
    env_kwargs: {residual_fraction: 0.2}       # --env-kwargs for every trial
    hyperparams: {n_steps: 256}                # --hyperparams for every trial
    space:                      # searched: an option, hyperparams.KEY or env_kwargs.KEY
      hyperparams.learning_rate: [1.0e-4, 3.0e-4]          # a list: grid values
      # env_kwargs.residual_fraction: {uniform: [0.05, 0.3]}  # a distribution: Optuna
    # search: {samples: 8, seed: 0}            # Optuna only (a distribution in space)
    pruning: {grace_period: 8192, reduction_factor: 2}     # ASHA over env steps; omit: none
    resources: {cpus_per_trial: 1, max_concurrent: null}

With lists only, the trials are the grid's configurations times the seeds. With a
distribution (``uniform``, ``loguniform``, ``randint``, ``choice``), Tune's OptunaSearch
(TPE, ``search.seed``) samples ``search.samples`` configurations, each run once per seed
(Tune's Repeater; Optuna sees the mean over the seeds); lists are then categorical choices.
Bad input ends the command with one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import os
import queue
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

# The sweep file's reader lives in sweep_file; its names stay importable from here.
from contour_env.learn.sweep_file import (  # noqa: F401
    DISTRIBUTIONS,
    Sweep,
    _is_distribution,
    load_sweep,
)
from contour_env.learn.training import UsageError, build_parser, prepare, train_one

__all__ = [
    "Sweep",
    "TrialRun",
    "check_ray_address",
    "load_sweep",
    "main",
    "run_sweep",
    "trial_argv",
    "trial_configs",
]

#: What a trial reports to Tune and what ASHA and the final table rank by (lower is better).
METRIC = "best_val_score"


# ---------------------------------------------------------------- trials
def trial_configs(sweep: Sweep) -> list[dict[str, Any]]:
    """The grid's configurations (every searched key to one value), in file order."""
    keys = list(sweep.space)
    return [dict(zip(keys, vals, strict=True)) for vals in itertools.product(*sweep.space.values())]


def config_id(sweep: Sweep, config: Mapping[str, Any]) -> str:
    """``<sweep name>_<8 hex digits>``: the run name of a configuration (all its seeds)."""
    text = json.dumps({k: config[k] for k in sweep.space}, sort_keys=True, default=str)
    return f"{sweep.name}_{hashlib.sha256(text.encode()).hexdigest()[:8]}"


def _flag(key: str) -> str:
    return "--" + key.replace("_", "-")


def _yaml_value(v: Any, sort_keys: bool = True) -> str:
    """``v`` as one line of YAML (a scalar's dump ends in ``...``, dropped)."""
    text = yaml.safe_dump(v, default_flow_style=True, width=10_000, sort_keys=sort_keys)
    return text.strip().removesuffix("...").strip()


def _negatable() -> set[str]:
    """train.py's ``--X/--no-X`` options (false: ``--no-X``)."""
    return {
        a.dest for a in build_parser()._actions if isinstance(a, argparse.BooleanOptionalAction)
    }


def trial_argv(sweep: Sweep, config: Mapping[str, Any], seed: int, runs_dir: Path) -> list[str]:
    """The train.py command line of one trial (``runs_dir/<config id>_seed<seed>/``)."""
    options = dict(sweep.options)
    hyper, env = dict(sweep.hyperparams), dict(sweep.env_kwargs)
    for key, v in config.items():
        head, _, tail = key.partition(".")
        if head == "hyperparams":
            hyper[tail] = v
        elif head == "env_kwargs":
            env[tail] = v
        elif key not in ("algo", "mode"):
            options[key.replace("-", "_")] = v
    argv = ["--algo", str(config["algo"]), "--mode", str(config["mode"]), "--seed", str(seed)]
    argv += ["--out", str(runs_dir), "--name", config_id(sweep, config), "--force"]
    if sweep.minutes is not None:
        argv += ["--max-minutes", repr(sweep.minutes)]
    if sweep.timesteps is not None:
        argv += ["--timesteps", str(sweep.timesteps)]
    negatable = _negatable()
    for key, v in options.items():
        if v is None:  # refused by load_sweep; never an option's value
            raise UsageError(f"options: {key} is null")
        if v is True:
            argv.append(_flag(key))
        elif v is False:  # an on/off flag (load_sweep allows bools only there): off
            if key in negatable:
                argv.append("--no-" + key.replace("_", "-"))
        elif isinstance(v, list):
            argv += [_flag(key), *(str(x) for x in v)]
        else:
            argv += [_flag(key), str(v)]
    for flag, kv in (("--hyperparams", hyper), ("--env-kwargs", env)):
        if kv:
            argv += [flag, *(f"{k}={_yaml_value(v)}" for k, v in kv.items())]
    return argv


def _prepare(argv: Sequence[str]):
    """train.py's own checks of a trial's command line: (args, settings)."""
    try:
        args = build_parser().parse_args(list(argv))
    except SystemExit:  # --help and the like
        raise UsageError(f"train.py options {' '.join(argv)!r} are not valid") from None
    return args, prepare(args)


def expected_trials(sweep: Sweep) -> int:
    """How many trials the sweep runs: grid configurations (or Optuna's samples) x seeds."""
    n = sweep.samples if sweep.optuna else len(trial_configs(sweep))
    return n * len(sweep.seeds)


def check_trials(sweep: Sweep, runs_dir: Path) -> int:
    """Run train.py's checks on every grid configuration (with Optuna: each distribution at
    both ends, a choice at every value) before Ray starts; returns the number of trials."""
    space = {k: (v if not _is_distribution(v) else _probes(v)) for k, v in sweep.space.items()}
    probe = Sweep(**{**sweep.__dict__, "space": space})
    for config in trial_configs(probe):
        try:
            _prepare(trial_argv(probe, config, sweep.seeds[0], runs_dir))
        except UsageError as exc:
            raise UsageError(f"{sweep.source}: configuration {config}: {exc}") from None
    return expected_trials(sweep)


def _probes(dist: Mapping[str, Any]) -> list[Any]:
    """The values of a distribution train.py's checks see: its ends (randint's high is
    excluded), or every choice."""
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        return list(args)
    lo, hi = args[0], (args[1] - 1 if kind == "randint" else args[1])
    return [lo] if lo == hi else [lo, hi]


class TrialRun:
    """One trial's train_one in a thread: its validations come out of :meth:`next_result`,
    :meth:`stop` asks it to end early (it then ends like a ``--max-minutes`` stop) and waits.

    Independent of Tune, so the pruning path is testable on its own.
    """

    def __init__(self, argv: Sequence[str], extra: Mapping[str, Any] | None = None):
        self.argv = list(argv)
        self.extra = dict(extra or {})
        self.args, self.settings = _prepare(self.argv)
        self.seed = self.settings["seeds"][0]
        self.folder = Path(self.settings["folders"][0])
        self.results: queue.Queue = queue.Queue()
        self.stop_requested = threading.Event()
        self.stopped_early = False
        self.run = None
        self.config: dict[str, Any] | None = None
        self.error: BaseException | None = None
        self._sent = 0  # validation rows put on the queue
        self._thread = threading.Thread(target=self._train, name="train_one", daemon=True)

    def start(self) -> TrialRun:
        self._thread.start()
        return self

    def _reporter(self, run):
        from stable_baselines3.common.callbacks import BaseCallback

        trial = self
        trial.run = run

        class Reporter(BaseCallback):
            """Puts each new validation row on the queue; False once a stop is asked."""

            def _on_step(self) -> bool:
                trial._send_new_rows()
                if trial.stop_requested.is_set():
                    trial.stopped_early = True
                    run.note("stopped by the sweep's scheduler (pruned)")
                    return False
                return True

        return Reporter(verbose=0)

    def _send_new_rows(self) -> None:
        curve = self.run.curve if self.run is not None else []
        while self._sent < len(curve):
            self.results.put(("result", dict(curve[self._sent])))
            self._sent += 1

    def _train(self) -> None:
        # config.yaml records sys.argv as the run's command line: the equivalent train.py one.
        argv0, sys.argv = sys.argv, ["train/train.py", *self.argv]
        try:
            self.config = train_one(
                self.args, self.settings, self.seed, self.folder, [self._reporter]
            )
            self._send_new_rows()  # the final validation
            self.results.put(("done", self.config))
        except BaseException as exc:  # reported to Tune as the trial's error
            self.error = exc
            self.results.put(("error", exc))
        finally:
            sys.argv = argv0
            self._write_trial_json()

    @property
    def status(self) -> str:
        if self.error is not None:
            return "error"
        if self.config is None:
            return "running"
        return "pruned" if self.stopped_early else "done"

    def _write_trial_json(self) -> None:
        from contour_env.learn.runs import write_text_atomic

        if not self.folder.is_dir():
            return
        doc = {
            **self.extra,
            "status": self.status,
            "error": f"{type(self.error).__name__}: {self.error}" if self.error else None,
            "argv": ["train/train.py", *self.argv],
            "best_val_score": self.run.best if self.run is not None else None,
            "best_timesteps": self.run.best_step if self.run is not None else None,
            "num_timesteps": (self.config or {}).get("num_timesteps"),
        }
        write_text_atomic(self.folder / "trial.json", json.dumps(doc, indent=1, allow_nan=True))

    def next_result(self) -> tuple[str, Any]:
        """("result", learning-curve row), ("done", config) or ("error", exception)."""
        return self.results.get()

    def stop(self, timeout: float | None = None) -> None:
        self.stop_requested.set()
        self._thread.join(timeout)


def trial_seed(sweep: Sweep, config: Mapping[str, Any]) -> int:
    """A trial's seed: the grid's ``seed``, or with Optuna the seed of Tune's Repeater index."""
    if "__trial_index__" in config:
        return sweep.seeds[config["__trial_index__"]]
    return config["seed"]


def _metrics(row: Mapping[str, Any]) -> dict[str, Any]:
    def num(x):
        x = float(x)
        return x if math.isfinite(x) else 1e9  # Tune's schedulers need finite numbers

    return {
        "val_score": num(row["val_score"]),
        METRIC: num(row["best_val_score"]),
        "timesteps": int(row["timesteps"]),
        "train_wall_s": float(row["wall_s"]),
    }


def _trainable_class():
    from ray import tune

    class SweepTrial(tune.Trainable):
        """A Tune trial: one train_one in a TrialRun; each step returns its next validation."""

        def setup(self, config, sweep: Sweep, runs_dir: str):
            self.sweep = sweep
            cfg = {k: config[k] for k in sweep.space}
            seed = trial_seed(sweep, config)
            extra = {"trial_id": self.trial_id, "config": cfg, "seed": seed}
            self.trial = TrialRun(trial_argv(sweep, cfg, seed, Path(runs_dir)), extra).start()
            self.last: dict[str, Any] = {}

        def step(self):
            kind, item = self.trial.next_result()
            if kind == "error":
                raise item
            if kind == "done":
                return {**self.last, "done": True, "run_folder": str(self.trial.folder)}
            self.last = _metrics(item)
            return {**self.last, "run_folder": str(self.trial.folder)}

        def save_checkpoint(self, checkpoint_dir):
            # Not a resumable state: a restored unfinished trial trains again from the start.
            return {"run_folder": str(self.trial.folder), "status": self.trial.status}

        def load_checkpoint(self, checkpoint):
            pass

        def cleanup(self):
            self.trial.stop()

    return SweepTrial


# ---------------------------------------------------------------- running the sweep
def _param_space(sweep: Sweep) -> dict[str, Any]:
    from ray import tune

    if not sweep.optuna:
        return {
            "cfg": tune.grid_search(trial_configs(sweep)),
            "seed": tune.grid_search(list(sweep.seeds)),
        }
    out = {}
    for k, v in sweep.space.items():
        if _is_distribution(v):
            kind, args = next(iter(v.items()))
            out[k] = tune.choice(args) if kind == "choice" else getattr(tune, kind)(*args)
        else:
            out[k] = tune.choice(v)
    return out


def _tuner_objects(sweep: Sweep, runs_dir: Path):
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    cls = _trainable_class()

    if not sweep.optuna:

        class GridTrial(cls):
            def setup(self, config, **kw):
                super().setup({**config["cfg"], "seed": config["seed"]}, **kw)

        base = GridTrial
    else:
        base = cls
    trainable = tune.with_resources(
        tune.with_parameters(base, sweep=sweep, runs_dir=str(runs_dir)),
        {"cpu": sweep.cpus_per_trial},
    )
    if sweep.pruning:
        scheduler = ASHAScheduler(
            time_attr="timesteps",
            max_t=max(sweep.timesteps or 10**12, sweep.pruning["grace_period"]),
            grace_period=sweep.pruning["grace_period"],
            reduction_factor=sweep.pruning["reduction_factor"],
        )
    else:
        scheduler = FIFOScheduler()
    search_alg, num_samples = None, 1
    if sweep.optuna:
        from ray.tune.search import Repeater
        from ray.tune.search.optuna import OptunaSearch

        search_alg = Repeater(
            OptunaSearch(seed=sweep.search_seed), repeat=len(sweep.seeds), set_index=True
        )
        num_samples = sweep.samples * len(sweep.seeds)
    tune_config = tune.TuneConfig(
        metric=METRIC,
        mode="min",
        scheduler=scheduler,
        search_alg=search_alg,
        num_samples=num_samples,
        max_concurrent_trials=sweep.max_concurrent,
        reuse_actors=False,
    )
    return trainable, tune_config


def check_ray_address(address: str, option: str, timeout_s: float = 5.0) -> None:
    """Raise UsageError unless a HOST:PORT (or ray://HOST:PORT) ``address`` takes a TCP
    connection within ``timeout_s``: ``ray.init`` retries an address where nothing listens for
    minutes. "auto" (Ray finds the local cluster itself, or says it has none) and "local" (a
    new local instance) are not checked."""
    import socket

    if address in ("auto", "local"):
        return
    hostport = address.removeprefix("ray://")
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise UsageError(f"{option} {address!r}: expected HOST:PORT, ray://HOST:PORT or auto")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise UsageError(
            f"{option} {address!r}: no Ray cluster answers there ({exc}); start one with "
            "ray start --head, or give its address"
        ) from None


def _init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Start or join Ray; returns whether this call started it (then the caller shuts it)."""
    import ray

    if ray.is_initialized():
        return False
    t0 = time.perf_counter()
    if address:
        check_ray_address(address, "--address")
        try:
            ray.init(address=address, log_to_driver=True)
        except ConnectionError as exc:  # "auto" with no cluster on this machine, and the like
            text = str(exc).strip()
            why = text.splitlines()[0].split(". ")[0].rstrip(".") if text else "ConnectionError"
            raise UsageError(
                f"--address {address!r}: no Ray cluster found ({why}); start one with "
                "ray start --head, or give its address"
            ) from None
    else:
        # Ray runs its workers at niceness 15: on a busy machine every other process then
        # takes a trial's time budget from it. Trials run at normal priority, as train.py does.
        os.environ.setdefault("RAY_worker_niceness", "0")
        ray.init(num_cpus=num_cpus, include_dashboard=False)
    print(
        f"ray: {'joined ' + address if address else 'started a local instance'} in "
        f"{time.perf_counter() - t0:.1f} s; {ray.cluster_resources().get('CPU', 0):g} CPUs"
    )
    return True


def _largest_node_cpus() -> float:
    """The CPU count of the largest alive node of the Ray instance this process joined."""
    import ray

    return max(
        (n.get("Resources", {}).get("CPU", 0.0) for n in ray.nodes() if n.get("Alive")),
        default=0.0,
    )


def _check_cpus_fit(sweep: Sweep, where: str) -> None:
    """A trial's ``cpus_per_trial`` must fit on one node, or Ray waits for one forever."""
    cpus = _largest_node_cpus()
    if sweep.cpus_per_trial > cpus:
        raise UsageError(
            f"{sweep.source}: resources cpus_per_trial {sweep.cpus_per_trial:g} is more than "
            f"the largest node of {where} has ({cpus:g} CPUs): no trial could start; lower it"
            + (" or raise --num-cpus" if where == "the local Ray instance" else "")
        )


def _first_difference(new: Any, old: Any, path: str = "") -> tuple[str, str, str] | None:
    """(key path, new value, old value) where two loaded YAML documents first differ."""
    if isinstance(new, Mapping) and isinstance(old, Mapping):
        for k in [*new, *(k for k in old if k not in new)]:
            key = f"{path}.{k}" if path else str(k)
            if k not in old:
                return key, _yaml_value(new[k], False), "without it"
            if k not in new:
                return key, "not given", f"with {_yaml_value(old[k], False)}"
            found = _first_difference(new[k], old[k], key)
            if found is not None:
                return found
        return None
    if type(new) is type(old) and new == old:
        return None
    return path or "(the whole file)", _yaml_value(new, False), f"with {_yaml_value(old, False)}"


def _check_resume_matches(sweep: Sweep, exp_dir: Path) -> None:
    """``--resume`` with the sweep file the sweep started with (its copy ``sweep.yaml``):
    another file would mix configurations (Tune restores the old trials as they were)."""
    copy = exp_dir / "sweep.yaml"
    try:
        old = yaml.safe_load(copy.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(
            f"--resume: cannot read the sweep's own copy {str(copy)!r} ({exc}), so cannot check "
            "that the sweep file is the one it started with: start anew with --force"
        ) from None
    new = yaml.safe_load(yaml.safe_dump(sweep.raw, sort_keys=False))
    found = _first_difference(new, old)
    if found is not None:
        key, now, then = found
        raise UsageError(
            f"--resume: sweep file {sweep.source} differs from the sweep's own copy {copy} at "
            f"{key!r} ({now}, it started {then}): resume with the file it started with, or "
            "start anew with --force"
        )


def _check_folder(path: str | Path, what: str) -> None:
    """Raise UsageError unless ``path`` is, or can be made as, a folder: its nearest existing
    ancestor (``path`` itself included) must be a folder, not a file."""
    from contour_env.learn.atomic import file_in_the_way, unwritable

    full = Path(path).absolute()
    p = file_in_the_way(full)
    if p is not None:
        where = "" if p == full else f": {str(p)!r}"
        raise UsageError(f"{what} {str(path)!r}{where} is not a folder")
    denied = unwritable(full)
    if denied is not None:
        where, why = denied
        raise UsageError(f"{what} {str(path)!r}: {str(where)!r} cannot be written ({why})")


def run_sweep(
    sweep: Sweep,
    out: str | Path = "runs/sweeps",
    address: str | None = None,
    num_cpus: int | None = None,
    resume: bool = False,
    force: bool = False,
    verbose: int = 1,
) -> list[dict[str, Any]]:
    """Run (or, with ``resume``, continue) the sweep on Ray; returns the table of trials by
    best validation score (see :func:`results_table`), also written beside the experiment.

    Every check runs before Ray starts; with ``force`` the old sweep folder is deleted only
    once Ray runs and the new sweep's Tune objects are made, right before its folder is
    written anew."""
    import shutil

    from ray import tune

    from contour_env.learn.atomic import replace_problem
    from contour_env.learn.runs import write_text_atomic

    if resume and force:
        raise UsageError(
            "give --resume or --force, not both: --resume continues the sweep, --force deletes "
            "it and starts anew"
        )
    if num_cpus is not None and not address and sweep.cpus_per_trial > num_cpus:
        raise UsageError(
            f"{sweep.source}: resources cpus_per_trial {sweep.cpus_per_trial:g} is more than "
            f"--num-cpus {num_cpus} gives the local Ray instance: no trial could start; lower "
            "it or raise --num-cpus"
        )
    _check_folder(out, "--out")
    exp_dir = Path(out).resolve() / sweep.name
    _check_folder(exp_dir, "sweep folder")
    runs_dir = exp_dir / "runs"
    n = check_trials(sweep, runs_dir)
    if resume:
        if not tune.Tuner.can_restore(str(exp_dir)):
            raise UsageError(f"--resume: no sweep to continue in {str(exp_dir)!r}")
        _check_resume_matches(sweep, exp_dir)
    elif exp_dir.exists():
        if not force:
            raise UsageError(
                f"sweep folder {str(exp_dir)!r} exists; pass --resume to continue it or "
                "--force to replace it"
            )
        problem = replace_problem(exp_dir, ("sweep.yaml", "sweep_results.json"), "a sweep's folder")
        if problem is not None:
            raise UsageError(f"sweep folder {str(exp_dir)!r}: {problem}")
    started = _init_ray(address, num_cpus)
    try:
        _check_cpus_fit(
            sweep, f"the Ray cluster at {address}" if address else "the local Ray instance"
        )
        trainable, tune_config = _tuner_objects(sweep, runs_dir)
        if resume:
            tuner = tune.Tuner.restore(
                str(exp_dir), trainable=trainable, resume_unfinished=True, restart_errored=True
            )
        else:
            if force and exp_dir.exists():
                shutil.rmtree(exp_dir)  # not before: a failed Ray start keeps the old sweep
            exp_dir.mkdir(parents=True)
            write_text_atomic(exp_dir / "sweep.yaml", yaml.safe_dump(sweep.raw, sort_keys=False))
            tuner = tune.Tuner(
                trainable,
                param_space=_param_space(sweep),
                tune_config=tune_config,
                run_config=tune.RunConfig(
                    name=sweep.name,
                    storage_path=str(exp_dir.parent),
                    verbose=verbose,
                    checkpoint_config=tune.CheckpointConfig(checkpoint_at_end=False),
                ),
            )
        print(f"sweep {sweep.name}: {n} trials -> {exp_dir}", flush=True)
        grid = tuner.fit()
    finally:
        if started:
            import ray

            ray.shutdown()
    rows = results_table(grid, sweep, runs_dir, _saved_states(exp_dir))
    _write_results(exp_dir, rows)
    return rows


def _saved_states(exp_dir: Path) -> dict[str, str]:
    """Tune's saved state of each trial (by trial folder): an interrupted sweep's running
    trials are PENDING there (they run again on --resume), TERMINATED in fit's results."""
    import logging

    from ray.tune import ExperimentAnalysis

    log = logging.getLogger("ray.tune.analysis.experiment_analysis")
    level = log.level
    log.setLevel(logging.ERROR)  # not a warning per trial that has no result yet
    try:
        return {str(t.path): t.status for t in ExperimentAnalysis(str(exp_dir)).trials}
    except Exception:  # no saved state: fit's own states stand
        return {}
    finally:
        log.setLevel(level)


#: A trial's statuses in the table: finished (a complete run folder), errored, the rest.
FINISHED = ("done", "pruned")


def results_table(
    grid, sweep: Sweep, runs_dir: Path | None = None, states: Mapping[str, str] | None = None
) -> list[dict[str, Any]]:
    """One row per expected trial (:func:`expected_trials`), from its run folder (trial.json,
    config.yaml), best first; a trial Tune never started (an interrupted sweep) is a row of
    status ``not run`` (with its configuration and seed where the sweep is a grid), one Tune
    stopped unfinished (Ctrl-C) ``interrupted``, whatever its folder says (``states``: Tune's
    saved state by trial folder, else fit's own)."""
    # Tune's own trial states (its results carry none): by trial folder.
    analysis = getattr(grid, "_experiment_analysis", None)
    trials = {str(t.path): t for t in getattr(analysis, "trials", None) or []}
    rows, blind = [], 0
    for r in grid:
        trial = trials.get(str(getattr(r, "path", None)))
        config = r.config or (trial.config if trial is not None else None)
        if not config:  # failed before its first result, or not started (interrupted)
            if r.error:
                err = _last_line(r.error)
                rows.append(
                    {"run": None, "status": "error", "best_val_score": math.nan, "error": err}
                )
                blind += 1
            continue  # a not-run row of its own below
        cfg = dict(config.get("cfg", config))
        seed = trial_seed(sweep, config)
        cfg = {k: cfg[k] for k in sweep.space if k in cfg}
        cid = config_id(sweep, cfg)
        folder = Path((r.metrics or {}).get("run_folder") or "")
        if not folder.name and runs_dir is not None and (runs_dir / f"{cid}_seed{seed}").is_dir():
            folder = runs_dir / f"{cid}_seed{seed}"  # errored before its first result
        info = _read_json(folder / "trial.json") if folder.name else {}
        conf = _read_yaml(folder / "config.yaml") if folder.name else {}
        best = (conf.get("best") or {}).get("val_score", info.get("best_val_score"))
        status = "error" if r.error else info.get("status", "unknown" if folder.name else "not run")
        state = (states or {}).get(str(getattr(r, "path", None)), getattr(trial, "status", None))
        if not r.error and state is not None and state not in ("TERMINATED", "ERROR"):
            status = "interrupted" if folder.name else "not run"  # Tune runs it on --resume
        rows.append(
            {
                "run": folder.name or f"{cid}_seed{seed}",
                "config_id": cid,
                "seed": seed,
                **{k: cfg.get(k) for k in sweep.space},
                "status": status,
                "best_val_score": float(best) if best is not None else math.nan,
                "best_timesteps": (conf.get("best") or {}).get("timesteps"),
                "final_val_score": conf.get("final_val_score"),
                "num_timesteps": conf.get("num_timesteps"),
                "wall_time_s": conf.get("wall_time_s"),
                "tune_best_val_score": (r.metrics or {}).get(METRIC),
                "folder": str(folder) if folder.name else None,
                "error": _last_line(r.error) if r.error else None,
            }
        )
    rows += _not_run_rows(sweep, rows, blind)
    # By score, ties (e.g. trials whose best is the base at step 0) by run name, so a resumed
    # sweep lists its trials in the same order as the run it resumes.
    rows.sort(key=lambda x: (math.isnan(x["best_val_score"]), x["best_val_score"], x["run"] or ""))
    return rows


def _not_run_rows(sweep: Sweep, rows: list[dict[str, Any]], blind: int) -> list[dict[str, Any]]:
    """Rows for the expected trials missing from ``rows`` (``blind`` of which are rows that
    name no configuration: they stand for as many of the missing ones)."""
    missing: list[dict[str, Any]] = []
    if not sweep.optuna:
        seen = {(r.get("config_id"), r.get("seed")) for r in rows}
        for cfg in trial_configs(sweep):
            cid = config_id(sweep, cfg)
            for seed in sweep.seeds:
                if (cid, seed) not in seen:
                    missing.append(
                        {"run": f"{cid}_seed{seed}", "config_id": cid, "seed": seed, **cfg}
                    )
        missing = missing[blind:]
    else:
        missing = [{"run": None} for _ in range(expected_trials(sweep) - len(rows))]
    return [{**m, "status": "not run", "best_val_score": math.nan, "error": None} for m in missing]


def trial_counts(rows: list[dict[str, Any]]) -> tuple[int, int, int]:
    """(finished, errored, did not run or finish) of the table's trials."""
    finished = sum(r["status"] in FINISHED for r in rows)
    errored = sum(r["status"] == "error" for r in rows)
    return finished, errored, len(rows) - finished - errored


def _last_line(exc: BaseException) -> str:
    """The innermost exception's line of a (Ray-wrapped) trial error."""
    lines = [s.strip() for s in str(exc).strip().splitlines() if s.strip()]
    return lines[-1] if lines else type(exc).__name__


def _read_json(p: Path) -> dict:
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return {}


def _read_yaml(p: Path) -> dict:
    try:
        return yaml.safe_load(p.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return {}


def _write_results(exp_dir: Path, rows: list[dict[str, Any]]) -> None:
    import csv
    import io

    from contour_env.learn.runs import write_text_atomic

    write_text_atomic(exp_dir / "sweep_results.json", json.dumps(rows, indent=1, allow_nan=True))
    buf = io.StringIO()
    if rows:
        keys = list(dict.fromkeys(k for r in rows for k in r))
        w = csv.DictWriter(buf, fieldnames=keys, restval="")
        w.writeheader()
        w.writerows(rows)
    write_text_atomic(exp_dir / "sweep_results.csv", buf.getvalue())


def print_table(rows: list[dict[str, Any]], sweep: Sweep) -> None:
    """The trials by best validation score (rich)."""
    from rich.console import Console
    from rich.table import Table

    searched = [
        k for k in sweep.space if len(sweep.space[k]) > 1 or _is_distribution(sweep.space[k])
    ]
    t = Table(title=f"sweep {sweep.name}: trials by best validation score (lower is better)")
    heads = [k.rpartition(".")[2] for k in searched]
    for col in ["#", "run", "seed", *heads, "status", "best val", "at step", "steps", "min"]:
        left = col in ("run", "status")
        t.add_column(col, justify="left" if left else "right", no_wrap=col == "run")
    for i, r in enumerate(rows, 1):
        wall = r.get("wall_time_s")
        t.add_row(
            str(i),
            str(r["run"]),
            str(r.get("seed")),
            *(_short(r.get(k)) for k in searched),
            r["status"] + (f" ({r['error']})" if r.get("error") else ""),
            f"{r['best_val_score']:.4f}",
            str(r.get("best_timesteps")),
            str(r.get("num_timesteps")),
            f"{wall / 60:.1f}" if isinstance(wall, (int, float)) else "-",
        )
    Console(width=None if sys.stdout.isatty() else 160).print(t)


def _short(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _ray_rss() -> dict[str, tuple[int, float]]:
    """(count, RSS MiB) of this process's descendants (a local Ray instance's), by kind."""
    import subprocess

    out = subprocess.run(["ps", "-eo", "pid,ppid,rss,args"], capture_output=True, text=True).stdout
    procs = {}
    for line in out.splitlines()[1:]:
        pid, ppid, kb, *args = line.split(None, 3)
        procs[int(pid)] = (int(ppid), int(kb), args[0] if args else "")
    mine, frontier = set(), {os.getpid()}
    while frontier:
        frontier = {p for p, (pp, _, _) in procs.items() if pp in frontier and p not in mine}
        mine |= frontier
    kinds = ("gcs_server", "raylet", "dashboard.py", "log_monitor", "DashboardAgent")
    kinds += ("RuntimeEnvAgent", "ray::IDLE", "default_worker")
    rows: dict[str, tuple[int, float]] = {}
    for p in mine:
        _, kb, args = procs[p]
        key = next((k for k in kinds if k in args), None)
        if key is None:
            continue  # ps itself
        n, mib = rows.get(key, (0, 0.0))
        rows[key] = (n + 1, mib + kb / 1024)
    return rows


def startup_cost(repeats: int = 3, num_cpus: int = 2) -> list[dict[str, Any]]:
    """Start and stop a local Ray instance ``repeats`` times: ``ray.init``'s wall time, the
    first task's round trip, the RSS of Ray's processes, and Acrobot-v1 steps timed in the
    same run as the anchor (``python train/sweep.py --startup-cost``)."""
    import gymnasium as gym
    import ray

    def acrobot(n=10_000):
        env = gym.make("Acrobot-v1")
        env.reset(seed=0)
        env.action_space.seed(0)
        t0 = time.perf_counter()
        for _ in range(n):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                env.reset()
        return n / (time.perf_counter() - t0)

    @ray.remote
    def pid():
        return os.getpid()

    if ray.is_initialized():
        raise UsageError("--startup-cost starts its own Ray instance; one is running here")
    os.environ.setdefault("RAY_worker_niceness", "0")
    rate = acrobot()
    rows = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        t1 = time.perf_counter()
        ray.get(pid.remote())
        t2 = time.perf_counter()
        time.sleep(1.0)
        rss = _ray_rss()
        ray.shutdown()
        rows.append({"init_s": t1 - t0, "first_task_s": t2 - t1, "rss": rss})
        time.sleep(1.0)
    rate = (rate + acrobot()) / 2
    for r in rows:
        r["acrobot_steps_per_s"] = rate
        r["init_acrobot_steps"] = r["init_s"] * rate
    return rows


def _print_startup(rows: list[dict[str, Any]]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title="a local Ray instance: start-up cost on this machine")
    for col in ("run", "ray.init (s)", "= Acrobot-v1 steps", "first task (s)", "RSS (MiB)"):
        t.add_column(col, justify="right")
    for i, r in enumerate(rows):
        total = sum(mib for _, mib in r["rss"].values())
        t.add_row(
            str(i),
            f"{r['init_s']:.1f}",
            f"{r['init_acrobot_steps']:.0f}",
            f"{r['first_task_s']:.2f}",
            f"{total:.0f}",
        )
    con = Console(width=None if sys.stdout.isatty() else 160)
    con.print(t)
    parts = ", ".join(f"{k} {n}x {mib:.0f}" for k, (n, mib) in sorted(rows[-1]["rss"].items()))
    con.print(f"RSS (MiB) of the last run by process: {parts}", markup=False)
    con.print(f"Acrobot-v1: {rows[0]['acrobot_steps_per_s']:.0f} steps/s (mean of before, after)")


def export_agent(run_dir: str | Path, dest: str | Path) -> Path:
    """A finished run's best model as a safe agent folder ``dest`` (the leaderboard loads it
    without --trust-agent-code), as ``python train/train.py --export RUN_DIR AGENT_DIR`` writes
    it: exported and converted beside ``dest``, renamed into place when both succeed."""
    from contour_env.learn.safe_agent import export_safe_agent

    try:
        export_safe_agent(run_dir, dest, "best")
    except (ValueError, FileExistsError) as exc:
        raise UsageError(f"--export-best: {exc}") from None
    return Path(dest)


def build_cli() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python train/sweep.py",
        description="Run a training sweep (a YAML sweep file) as Ray Tune trials.",
    )
    p.add_argument(
        "sweep_file", nargs="?", help="the sweep file (YAML; schema in contour_env.learn.sweep)"
    )
    p.add_argument("--out", help="folder of the sweeps (default runs/sweeps)")
    p.add_argument("--address", help="a running Ray cluster (default: start a local instance)")
    p.add_argument("--num-cpus", type=int, help="CPUs of the local instance (default: all)")
    p.add_argument("--resume", action="store_true", help="continue a stopped sweep")
    p.add_argument("--force", action="store_true", help="replace an existing sweep folder")
    p.add_argument(
        "--export-best",
        metavar="AGENT_DIR",
        help="write the best trial's best model as a safe agent folder (as train.py --export)",
    )
    p.add_argument(
        "--verbose",
        type=int,
        choices=range(4),
        default=1,
        metavar="{0,1,2,3}",
        help="Tune's verbosity (0-3, default 1)",
    )
    p.add_argument(
        "--startup-cost",
        action="store_true",
        help="instead of a sweep: time a local Ray instance's start-up (3 times) and its memory",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status."""
    args = build_cli().parse_args(argv)
    try:
        if args.num_cpus is not None and args.num_cpus < 1:
            raise UsageError(f"--num-cpus must be >= 1, got {args.num_cpus}")
        if args.address and args.num_cpus:
            raise UsageError("--num-cpus sizes a local instance; a cluster (--address) has its own")
        try:
            import ray  # noqa: F401
            from ray import tune  # noqa: F401
        except ImportError:
            raise UsageError("Ray Tune is not installed: pip install -e '.[distributed]'") from None
        if args.startup_cost:
            given = [
                (name, v)
                for name, v in (
                    ("a sweep file", args.sweep_file),
                    ("--out", args.out),
                    ("--address", args.address),
                    ("--resume", args.resume),
                    ("--force", args.force),
                    ("--export-best", args.export_best),
                )
                if v
            ]
            if given:
                raise UsageError(
                    f"--startup-cost times a local Ray instance and runs no sweep: "
                    f"{given[0][0]} is not for it (only --num-cpus is)"
                )
            _print_startup(startup_cost(num_cpus=args.num_cpus or 2))
            return 0
        if args.sweep_file is None:
            raise UsageError("give a sweep file (or --startup-cost)")
        if args.export_best and Path(args.export_best).exists():
            raise UsageError(f"--export-best {args.export_best!r} exists; remove it first")
        if args.export_best:
            _check_folder(Path(args.export_best).parent, "--export-best")
        sweep = load_sweep(args.sweep_file)
        os.environ.setdefault("PYTHONHASHSEED", "0")
        rows = run_sweep(
            sweep,
            args.out or "runs/sweeps",
            address=args.address,
            num_cpus=args.num_cpus,
            resume=args.resume,
            force=args.force,
            verbose=args.verbose,
        )
        print_table(rows, sweep)
        if args.export_best:
            ok = [r for r in rows if r["status"] in FINISHED and r.get("folder")]
            if not ok:
                raise UsageError("--export-best: no trial finished")
            dest = export_agent(ok[0]["folder"], args.export_best)
            print(
                f"exported {ok[0]['run']} (best model, validation {ok[0]['best_val_score']:.4f})"
                f" -> {dest} (a safe agent folder)"
            )
        finished, errored, left = trial_counts(rows)
        print(
            f"sweep {sweep.name}: of {len(rows)} trials, {finished} finished, {errored} errored, "
            f"{left} did not run or finish"
            + ("" if finished == len(rows) else "; run the same command with --resume to run them"),
            flush=True,
        )
        if finished != len(rows):
            return 1
    except UsageError as exc:
        print(f"sweep.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sweep.py: interrupted; continue with --resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
