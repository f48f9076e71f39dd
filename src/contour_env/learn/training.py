"""Train one agent with one command (``python train/train.py``; needs the ``[train]`` extra).

    python train/train.py --algo sac --mode residual --timesteps 300000 --seed 0

trains a Stable-Baselines3 agent on the train split's scenarios and writes one run folder per
seed, ``DIR/<name>_seed<k>/`` (default ``runs/sac_residual_seed0/``):

* ``model.zip`` (final), ``best_model.zip`` (best validation score, the untrained policy
  included), ``config.yaml`` (everything the run depends on; loadable by
  :func:`contour_env.learn.agents.load_agent_config`, so ``run_agent("runs/.../model.zip", ...)``
  and the leaderboard's ``--agent`` read it), ``learning_curve.csv``, ``evaluations.json``
  (every validation evaluation, per scenario and seed), ``monitor.csv`` (training episodes),
  ``logs/`` (SB3's progress.csv and, if tensorboard is installed, TensorBoard events),
  ``checkpoints/`` (periodic and final, with the replay buffer of the newest one) and
  ``vecnormalize.pkl`` when observations are normalised.

Hyperparameters: ``agents/hyperparams/{algo}_{mode}.yml`` in rl-baselines3-zoo's format (one
top-level key ``ContourTracking-v0``; on suite v2 ``agents/hyperparams/v2/{algo}_{mode}.yml``
where there is one), overridden by ``--hyperparams key=value`` (values read
as YAML; ``policy_kwargs.net_arch=[64,64]`` sets one entry of a mapping). ``policy_kwargs``
given as a string such as ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"`` is read by a
restricted literal parser (no ``eval``): literals, ``dict(...)`` calls and the names of
``torch.nn`` / ``torch.optim`` classes only.

Practice for residual and gain-scheduling agents: the last layer of the actor mean is
zero-initialised, so the untrained deterministic policy outputs exactly 0 (the base
controller, or its nominal gains); SAC's state-dependent log-std starts at ``--init-log-std``.
``--warmup-steps N`` (SAC, TD3, TQC) fills the replay buffer with base-controller transitions
(zero action plus Gaussian noise of std ``--warmup-noise``) before learning starts.

Evaluation: on the validation split (``--eval-seeds`` episode seeds from
``--eval-first-seed``, distinct from the leaderboard's 0..9) with
:func:`contour_env.learn.agents.run_agent`; the score is the leaderboard's headline aggregate, the
geometric mean over scenarios of the agent's mean contour RMS over CCCANTSMC's (paper gains),
run through the same code path, seeds paired. Lower is better; 1.0 is CCCANTSMC.

Any bad argument ends the command with one line on stderr and exit status 2.

The pieces, one concern each (every name is re-exported here):
:mod:`~contour_env.learn.hyperparams` (files, overrides, schedules, policy_kwargs),
:mod:`~contour_env.learn.algos` (the algorithms, the warm-up, the zeroed actor),
:mod:`~contour_env.learn.vec` (the scenario-mix VecEnv), :mod:`~contour_env.learn.validation`
(the validation score), :mod:`~contour_env.learn.runs` (run folders, checkpoints, provenance,
export) and :mod:`~contour_env.learn.settings` (the options and their checks); this module
trains one seed (:func:`train_one`) and runs the command (:func:`main`).
"""

from __future__ import annotations

import datetime as _dt
import inspect
import os
import shutil
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from contour_env.learn.algos import (
    OFF_POLICY,
    algo_class,
    algorithms,
    build_model,
    zero_init_actor,
)
from contour_env.learn.errors import UsageError
from contour_env.learn.hyperparams import (
    DEFAULT_POLICY,
    ENV_ID,
    HYPERPARAMS_DIR,
    REPO_ROOT,
    RESERVED,
    ZOO_KEYS,
    apply_overrides,
    hyperparams_file,
    load_hyperparams,
    parse_literal,
    resolve_hyperparams,
)
from contour_env.learn.runs import (
    PruningCheckpoint,
    Run,
    TrainingMonitor,
    _plain,
    checkpoint_companions,
    export_run,
    git_state,
    prune_buffers,
    versions,
    write_config,
)
from contour_env.learn.settings import build_parser, prepare
from contour_env.learn.validation import Validator, base_law
from contour_env.learn.vec import (
    REWARD_SCALE_SEEDS,
    ScenarioMixVecEnv,
    base_contour_rms,
    base_scaled_weights,
    engines_for,
    make_train_env,
)

# The names this module had before it was split (tests, train/train.py and other commands
# import them from here).
__all__ = [
    "DEFAULT_POLICY",
    "ENV_ID",
    "HYPERPARAMS_DIR",
    "OFF_POLICY",
    "REPO_ROOT",
    "RESERVED",
    "REWARD_SCALE_SEEDS",
    "ZOO_KEYS",
    "PruningCheckpoint",
    "Run",
    "ScenarioMixVecEnv",
    "TrainingMonitor",
    "UsageError",
    "Validator",
    "algorithms",
    "apply_overrides",
    "base_contour_rms",
    "base_scaled_weights",
    "build_model",
    "build_parser",
    "checkpoint_companions",
    "engines_for",
    "export_run",
    "git_state",
    "hyperparams_file",
    "load_hyperparams",
    "main",
    "make_train_env",
    "parse_literal",
    "prepare",
    "prune_buffers",
    "resolve_hyperparams",
    "train_one",
    "versions",
    "zero_init_actor",
]
_algo_class = algo_class  # its name before the split


def _resolved_algo_kwargs(cls: type, model, hp: Mapping[str, Any]) -> dict[str, Any]:
    """Every constructor argument: the given ones and the algorithm's defaults."""
    out = {}
    for k, p in inspect.signature(cls.__init__).parameters.items():
        if k in ("self", "env", *RESERVED) or p.kind is inspect.Parameter.VAR_KEYWORD:
            continue
        if k == "policy":
            out[k] = hp["policy"]
        elif k in hp["algo_kwargs"]:
            out[k] = hp["algo_kwargs"][k]
        elif p.default is not inspect.Parameter.empty:
            out[k] = p.default
    if hasattr(model, "learning_starts"):
        out["learning_starts"] = int(model.learning_starts)
    return _plain(out)


def _resume_model(args, s: dict[str, Any], venv, seed: int):
    """The model of ``--resume`` with its replay buffer and VecNormalize, if saved beside it."""
    from stable_baselines3.common.vec_env import VecNormalize

    vecnorm = None
    buf, norm_file = checkpoint_companions(s["resume"])
    if s["hp"]["normalize"] or norm_file is not None:
        if norm_file is None:
            raise UsageError(f"--resume {str(s['resume'])!r}: no VecNormalize file beside it")
        venv = vecnorm = VecNormalize.load(str(norm_file), venv)
        vecnorm.training = True
    try:
        model = s["cls"].load(str(s["resume"]), env=venv, device=args.device)
    except (ValueError, KeyError) as exc:
        raise UsageError(f"--resume {str(s['resume'])!r}: {str(exc).splitlines()[0]}") from None
    except Exception as exc:  # e.g. a PPO model loaded as SAC: SB3 fails on its policy's parts
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise UsageError(
            f"--resume {str(s['resume'])!r}: not a model {s['algo']} can continue "
            f"({type(exc).__name__}: {first})"
        ) from None
    model.set_random_seed(seed)
    if buf is not None and hasattr(model, "load_replay_buffer"):
        model.load_replay_buffer(str(buf))
    resumed = {
        "from": str(s["resume"]),
        "num_timesteps": int(model.num_timesteps),
        "replay_buffer": str(buf) if buf is not None else None,
    }
    if s["algo"] in OFF_POLICY and buf is None:
        print(f"warning: no replay buffer beside {s['resume']}; it starts empty", file=sys.stderr)
    return model, venv, vecnorm, resumed


def _model_for_run(args, s: dict[str, Any], venv, seed: int):
    """The model of a run (new, or loaded for --resume) and its VecNormalize, if any."""
    from stable_baselines3.common.vec_env import VecNormalize

    if s["resume"] is not None:
        return _resume_model(args, s, venv, seed)
    hp = s["hp"]
    vecnorm = None
    if hp["normalize"]:
        venv = vecnorm = VecNormalize(venv, **hp["normalize_kwargs"])
    model = build_model(
        s["algo"],
        venv,
        hp,
        seed,
        zero_init=s["zero_init"],
        init_log_std=args.init_log_std,
        device=args.device,
        verbose=args.verbose,
        warmup_steps=args.warmup_steps,
        warmup_noise=args.warmup_noise,
    )
    return model, venv, vecnorm, None


class _TrainEnv(NamedTuple):
    venv: Any
    scenarios: dict[str, Any]  # name -> the Scenario trained on
    engines: dict[str, str]
    eval_engines: dict[str, str]
    base_rms: dict[str, float]


def _train_env(args, s: dict[str, Any], seed: int, folder: Path) -> _TrainEnv:
    """The training VecEnv of one run: scenarios, engines and per-scenario reward scales."""
    from contour_env.model.scenarios import get_scenario

    env_kwargs = s["env_kwargs"]
    # --q0-spread: the training scenarios with a wider initial-state spread (validation keeps
    # the suite's own scenarios).
    # --shapes: the generated scenarios (learn.shapes) beside the split's.
    shapes = s.get("shapes") or {}
    train_objs = {n: shapes[n] if n in shapes else get_scenario(n) for n in s["train"]}
    if s["q0_spread"] is not None:
        train_objs = {n: sc.replace(q0_spread_rad=s["q0_spread"]) for n, sc in train_objs.items()}
    engines = engines_for(list(train_objs.values()), env_kwargs, args.engine)
    guard = list((s.get("guard") or {}).values())
    eval_engines = engines_for(s["val"] + guard, env_kwargs, args.eval_engine)
    per_scenario: dict[str, dict[str, Any]] = {}
    base_rms: dict[str, float] = {}
    if args.reward_scale == "base":
        from contour_env.envs.env import DEFAULT_REWARD_WEIGHTS

        base_rms = base_contour_rms(list(train_objs.values()), env_kwargs, engines)
        weights = {**DEFAULT_REWARD_WEIGHTS, **dict(env_kwargs.get("reward_weights") or {})}
        for n, rms in base_rms.items():
            per_scenario[n] = {"reward_weights": base_scaled_weights(weights, rms)}
    venv = make_train_env(
        list(train_objs.values()),
        s["n_envs"],
        env_kwargs,
        engines,
        seed,
        str(folder / "monitor.csv"),
        per_scenario,
        s["env_scenarios"],
    )
    return _TrainEnv(venv, train_objs, engines, eval_engines, base_rms)


_warned_tensorboard = False


def _set_logger(model, folder: Path, verbose: int) -> None:
    """SB3's logger: progress.csv, stdout if verbose, TensorBoard if it is installed."""
    global _warned_tensorboard
    from stable_baselines3.common import logger as sb3_logger

    formats = ["csv"] + (["stdout"] if verbose else [])
    # SB3 binds SummaryWriter when its logger module is imported; ask it, not `import
    # tensorboard` (a tensorboard installed after that import would crash the logger).
    if getattr(sb3_logger, "SummaryWriter", None) is not None:
        formats.append("tensorboard")
    elif not _warned_tensorboard:
        print("warning: tensorboard is not installed; no TensorBoard logs", file=sys.stderr)
        _warned_tensorboard = True
    model.set_logger(sb3_logger.configure(str(folder / "logs"), formats))


def _run_config(args, s, seed: int, started: str, env: _TrainEnv, model, validator, resumed):
    """config.yaml of a run as it starts (the summary is added when it ends)."""
    from contour_env.model.scenarios import get_scenario

    hp = s["hp"]
    return {
        "name": f"{s['name']}_seed{seed}",
        "algo": s["algo"],
        "mode": s["mode"],
        "seed": seed,
        "env_kwargs": s["env_kwargs"],
        "base": s["base"],
        "reward_scale": args.reward_scale,
        "reward_scale_base_contour_rms_m": env.base_rms or None,
        "q0_spread_rad": s["q0_spread"],
        "status": "running",
        "started": started,
        "timesteps_requested": s["timesteps"],
        "n_envs": s["n_envs"],
        "hyperparams_file": s["conf_file"],
        "hyperparams_given": _plain(s["hp_raw"]),
        "hyperparameters": _resolved_algo_kwargs(s["cls"], model, hp),
        "normalize": hp["normalize"],
        "normalize_kwargs": _plain(hp["normalize_kwargs"]),
        "zero_init": s["zero_init"],
        "init_log_std": args.init_log_std if s["algo"] in ("sac", "tqc") else None,
        "warmup_steps": args.warmup_steps,
        "warmup_noise": args.warmup_noise if args.warmup_steps else None,
        "train_scenarios": [
            {"name": n, "hash": env.scenarios[n].hash, "engine": env.engines[n]} for n in s["train"]
        ],
        "env_scenarios": s["env_scenarios"],
        "env_weights": s["env_weights"],
        # --shapes: the generated scenarios whole (learn.shapes), to rebuild them without it.
        "shapes": {
            "count": len(s["shapes"]),
            "seed": s["shape_seed"],
            "timing": s.get("shape_timing", "speed"),
            "scenarios": [sc.to_dict() for sc in s["shapes"].values()],
        }
        if s.get("shapes")
        else None,
        "validation_scenarios": [
            {"name": n, "hash": get_scenario(n).hash, "engine": env.eval_engines[n]}
            for n in s["val"]
        ],
        "validation_seeds": list(validator.seeds) if validator else [],
        # --guard-shapes: the validator's guard scenarios whole, to rebuild them without it.
        "validation_guard": {
            "count": len(s["guard"]),
            "seed": args.guard_shape_seed,
            "seeds": list(validator.guard_seeds) if validator else [],
            "scenarios": [sc.to_dict() for sc in s["guard"].values()],
        }
        if s.get("guard")
        else None,
        "validation_reference": "CCCANTSMC",
        # The suite of the run's scenarios (settings.suite_record); None if they span suites.
        "suite_version": s["suite"]["version"] if s["suite"] else None,
        "suite": s["suite"],
        "resumed": resumed,
        "cli": {**vars(args), "argv": sys.argv[1:]},
        "versions": versions(),
        "git": git_state(),
    }


def _callbacks(args, s, run: Run, vecnorm, t0: float, ckpt_dir: Path) -> list:
    callbacks = [TrainingMonitor(run, args.eval_freq, None)]
    if args.max_minutes is not None:
        callbacks[0].deadline = t0 + 60.0 * args.max_minutes
    if args.checkpoint_freq > 0:
        callbacks.append(
            PruningCheckpoint(
                save_freq=max(args.checkpoint_freq // s["n_envs"], 1),
                save_path=str(ckpt_dir),
                name_prefix="model",
                save_replay_buffer=s["algo"] in OFF_POLICY,
                save_vecnormalize=vecnorm is not None,
            )
        )
    return callbacks


def _progress_bar(option: bool | None) -> bool:
    """``--progress-bar`` (default: on a terminal), off if rich or tqdm is missing."""
    progress = sys.stderr.isatty() if option is None else option
    if progress:
        try:
            import rich  # noqa: F401
            import tqdm  # noqa: F401
        except ImportError:
            return False
    return progress


def _learn(args, s, model, callbacks: list, validator) -> float:
    """``model.learn``; returns the seconds spent training (validation time not counted)."""
    if s["timesteps"] <= 0:
        return 0.0
    t1 = time.time()
    ev0 = validator.seconds if validator else 0.0
    model.learn(
        total_timesteps=s["timesteps"],
        callback=callbacks,
        reset_num_timesteps=s["resume"] is None,
        progress_bar=_progress_bar(args.progress_bar),
    )
    return time.time() - t1 - ((validator.seconds if validator else 0.0) - ev0)


def _save_final(model, folder: Path, vecnorm, s, run: Run) -> None:
    """Final model, its checkpoint (with the replay buffer: resumable), final validation."""
    ckpt_dir = folder / "checkpoints"
    model.save(folder / "model.zip")
    if vecnorm is not None:
        vecnorm.save(str(folder / "vecnormalize.pkl"))
    ckpt_dir.mkdir(exist_ok=True)
    n = int(model.num_timesteps)
    model.save(ckpt_dir / f"model_{n}_steps.zip")
    if s["algo"] in OFF_POLICY:
        model.save_replay_buffer(str(ckpt_dir / f"model_replay_buffer_{n}_steps.pkl"))
        prune_buffers(ckpt_dir)
    if vecnorm is not None:
        vecnorm.save(str(ckpt_dir / f"model_vecnormalize_{n}_steps.pkl"))
    if not run.curve or run.curve[-1]["timesteps"] != n:
        run.evaluate(model)
    if not (folder / "best_model.zip").exists():
        model.save(folder / "best_model.zip")  # no validation: the final model


def _summary(model, steps: int, wall: float, train_s: float, validator, run: Run) -> dict:
    """The entries config.yaml gets when the run ends (done, failed or interrupted)."""
    return {
        "finished": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": round(wall, 1),
        "num_timesteps": int(model.num_timesteps),
        "train_steps": steps,
        "train_time_s": round(train_s, 1),
        "env_steps_per_s": round(steps / train_s, 1) if train_s > 0 else None,
        "validation_time_s": round(validator.seconds, 1) if validator else 0.0,
        "best": {"val_score": run.best, "timesteps": run.best_step}
        | ({"harm": run.best_harm, "select": run.select} if run.best_harm is not None else {})
        | ({"chattering": run.best_chattering} if run.best_chattering is not None else {})
        | ({"chattering_tol": run.chattering_tol} if run.chattering_tol is not None else {}),
        "final_val_score": run.curve[-1]["val_score"] if run.curve else None,
        "notes": run.notes,
    }


def _setup(args, s: dict[str, Any], seed: int, folder: Path):
    """Folder, seeds, env, model, logger, validator and run of one seed (nothing trained)."""
    import torch
    from stable_baselines3.common.utils import set_random_seed

    if folder.exists():
        shutil.rmtree(folder)  # --force (checked in prepare)
    folder.mkdir(parents=True)
    torch.set_num_threads(args.torch_threads)
    set_random_seed(seed)
    env = _train_env(args, s, seed, folder)
    try:
        model, venv, vecnorm, resumed = _model_for_run(args, s, env.venv, seed)
    except UsageError:
        env.venv.close()
        shutil.rmtree(folder, ignore_errors=True)  # nothing was trained
        raise
    _set_logger(model, folder, args.verbose)
    validator = None
    if args.eval_seeds > 0 and s["val"]:
        seeds = range(args.eval_first_seed, args.eval_first_seed + args.eval_seeds)
        base = base_law(s["env_kwargs"]) if args.select == "no-harm" else None
        guard = list((s.get("guard") or {}).values())
        gseeds = range(args.eval_first_seed, args.eval_first_seed + s.get("guard_seeds", 0))
        validator = Validator(
            s["val"],
            list(seeds),
            s["env_kwargs"],
            env.eval_engines,
            base=base,
            guard=guard,
            guard_seeds=list(gseeds) if guard else None,
        )
    return env, model, venv, vecnorm, resumed, validator


def train_one(
    args, s: dict[str, Any], seed: int, folder: Path, callbacks: Sequence[Any] = ()
) -> dict[str, Any]:
    """Train one seed into ``folder``; returns the summary written into config.yaml.

    ``callbacks``: functions of the :class:`Run` that return more SB3 callbacks (a sweep's
    reporter, :mod:`contour_env.learn.sweep`), called after the validation monitor at every
    step; one returning False stops training, which then ends as usual (final model, final
    validation, config.yaml)."""
    t0 = time.time()
    started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    env, model, venv, vecnorm, resumed, validator = _setup(args, s, seed, folder)
    run = Run(
        folder,
        validator,
        t0,
        select=args.select,
        harm_tol=args.harm_tol,
        chattering_tol=args.chattering_tol,
    )
    run.vecnorm = vecnorm
    for msg in s["notes"]:
        run.note(msg)
    config = _run_config(args, s, seed, started, env, model, validator, resumed)
    write_config(folder, config)
    print(
        f"[{folder.name}] {s['algo']} {s['mode']}: {s['timesteps']} steps, {s['n_envs']} envs "
        f"over {len(s['train'])} scenarios ({', '.join(sorted(set(env.engines.values())))} "
        "engine)",
        flush=True,
    )
    steps0 = int(model.num_timesteps)
    train_s = 0.0
    try:
        run.evaluate(model)
        cbs = _callbacks(args, s, run, vecnorm, t0, folder / "checkpoints")
        cbs += [make(run) for make in callbacks]
        train_s = _learn(args, s, model, cbs, validator)
        _save_final(model, folder, vecnorm, s, run)
        config["status"] = "done"
    except BaseException as exc:
        config["status"] = f"failed: {type(exc).__name__}: {exc}"
        raise
    finally:
        wall = time.time() - t0
        steps = int(model.num_timesteps) - steps0
        config.update(_summary(model, steps, wall, train_s, validator, run))
        write_config(folder, config)
        venv.close()
    rate = (
        f" ({config['env_steps_per_s']} env steps/s while training,"
        f" {steps / wall:.0f} over the wall time with validation)"
        if train_s > 0 and wall > 0
        else ""
    )
    best = (
        f"best validation score {run.best:.4f} at {run.best_step} steps"
        if validator is not None
        else "no validation"
    )
    print(f"[{folder.name}] done: {steps} steps in {wall:.0f} s{rate}; {best} -> {folder}")
    return config


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (``python train/train.py --help``); returns the exit status."""
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    try:
        args = build_parser().parse_args(argv)
        if args.export:
            which = args.export_model or "best"
            out = export_run(*args.export, which=which, force=args.force)
            print(f"exported {args.export[0]} ({which} model) -> {out}")
            return 0
        settings = prepare(args)
    except UsageError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    try:
        for seed, folder in zip(settings["seeds"], settings["folders"], strict=True):
            train_one(args, settings, seed, folder)
    except UsageError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("train.py: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    raise SystemExit(main())
