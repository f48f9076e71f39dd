"""The training command's options, checked and resolved into one run's settings.

:func:`build_parser` is the command line of ``python train/train.py``; :func:`prepare` checks
every argument and resolves the settings (algorithm, scenarios, hyperparameters, env kwargs,
run folders) without building or writing anything, so a bad argument costs nothing.
(rl-zoo's ``rl_zoo3.train`` parser reads ``--hyperparams`` and ``--env-kwargs`` with
``eval()``; here they are YAML.)
"""

from __future__ import annotations

import argparse
import difflib
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from contour_env.learn import yamltext
from contour_env.learn.algos import OFF_POLICY, algo_class
from contour_env.learn.atomic import file_in_the_way, replace_problem, unwritable
from contour_env.learn.errors import UsageError
from contour_env.learn.hyperparams import (
    _as_mapping,
    apply_overrides,
    hyperparams_file,
    load_hyperparams,
    resolve_hyperparams,
)
from contour_env.learn.runs import _plain
from contour_env.learn.shapes import GUARD_SHAPE_SEED, TIMINGS

#: What a run folder holds from its first seconds on (a run killed early included): the files
#: and folders --force may delete it for.
_RUN_MARKERS = ("config.yaml", "monitor.csv", "logs", "checkpoints", "trial.json")

#: The values of train.py's options that it checks itself (one line, in :func:`prepare`),
#: by option name; the sweep file's option check names them too.
OPTION_CHOICES: dict[str, tuple[str, ...]] = {
    "split": ("train", "validation"),
    "zero_init": ("auto", "on", "off"),
    "engine": ("fast", "auto", "numpy"),
    "eval_engine": ("fast", "auto", "numpy"),
    "select": ("score", "no-harm"),
    "reward_scale": ("none", "base"),
    "shape_timing": tuple(TIMINGS),
}

__all__ = ["build_parser", "prepare", "suite_record"]

#: env kwargs that do not define the agent's env (training machinery only).
_NOT_AGENT_KWARGS = ("scenario", "render_size", "engine")


class _Parser(argparse.ArgumentParser):
    """argparse with errors as one line (and exit status 2)."""

    def error(self, message: str):
        raise UsageError(message)


def _training_options(a) -> None:
    a("--algo", help="sac, td3, ppo (tqc, recurrentppo with sb3-contrib); required")
    a("--mode", default="residual", help="action mode: residual, gains or torque")
    a("--split", default="train", help="scenarios to train on: train or validation")
    a(
        "--suite",
        help="suite version whose splits and tuned base (CCCANTSMC-tuned, PID-tuned) to use: v1 "
        "or v2 (default: v2, or the one suite holding every --scenarios/--val-scenarios name)",
    )
    a("--scenarios", nargs="+", help="train on these scenarios instead of the whole split")
    a("--val-scenarios", nargs="+", help="validation scenarios (default: the validation split)")
    a("--timesteps", type=int, help="env steps (default: n_timesteps of the hyperparameters)")
    a("--seed", type=int, help="the run's seed (default 0)")
    a("--seeds", type=int, nargs="+", help="several seeds, one run folder each")
    a("--n-envs", type=int, help="parallel envs (default: n_envs of the file, else 1 per scenario)")
    a(
        "--env-weights",
        nargs="+",
        default=[],
        metavar="SCENARIO=K",
        help="give a training scenario K envs per round of the round-robin (default 1 each); "
        "--n-envs must then be a multiple of the round's length",
    )
    a("--out", default="runs", help="folder of the run folders (default runs/)")
    a("--name", help="run name (default <algo>_<mode>); folders are <name>_seed<k>")
    a(
        "--conf-file",
        help="hyperparameter file (default: the suite's own, "
        "agents/hyperparams/v2/<algo>_<mode>.yml on v2 where there is one, else "
        "agents/hyperparams/<algo>_<mode>.yml)",
    )
    a("--hyperparams", nargs="+", default=[], metavar="KEY=VALUE", help="overrides (YAML values)")
    a("--env-kwargs", nargs="+", default=[], metavar="KEY=VALUE", help="env keyword arguments")
    a("--controller", help="base controller: a name or CCCANTSMC-tuned (default CCCANTSMC)")
    a(
        "--reward-scale",
        default="none",
        help="none, or base: divide each training scenario's reward by the base controller's "
        "contour RMS there in mm (every scenario counts alike, as in the relative score)",
    )
    a("--residual-fraction", type=float, help="residual bound, fraction of the torque limit")
    a(
        "--q0-spread",
        type=float,
        metavar="RAD",
        help="train from initial joint angles drawn uniformly within +-RAD of each training "
        "scenario's start (default: the scenario's own spread, 0.02 rad in the suite)",
    )
    a(
        "--shapes",
        type=int,
        default=0,
        metavar="N",
        help="add N generated training scenarios: the train scenarios' worlds, round-robin, on "
        "random polygons and ellipses (contour_env.learn.shapes; one env each at least)",
    )
    a("--shape-seed", type=int, default=0, help="seed of the --shapes draws (default 0)")
    a(
        "--shape-timing",
        default="speed",
        help="timing of the --shapes polygons: speed (one constant speed, default) or edge (the "
        "same lap, every edge the same time, so the speed changes at each corner as on the "
        "paper triangle)",
    )
    a("--agent-period", type=int, help="control ticks per agent step (default 5)")
    a("--resume", metavar="CHECKPOINT.zip", help="continue training a saved model")


def _machinery_options(a) -> None:
    a(
        "--eval-freq",
        type=int,
        default=25_000,
        help="env steps between validations (0: only before and after training; "
        "--eval-seeds 0: none)",
    )
    a("--eval-seeds", type=int, default=3, help="episode seeds per validation scenario")
    a("--eval-first-seed", type=int, default=10_000, help="first validation episode seed")
    a("--eval-engine", default="fast", help="validation engine: fast (where supported) or numpy")
    a(
        "--select",
        default="score",
        help="which validated model is best_model.zip: score (the lowest validation score) or "
        "no-harm (the lowest score among those at most --harm-tol worse than the base "
        "controller on every validation scenario; residual and gains modes)",
    )
    a(
        "--harm-tol",
        type=float,
        default=0.05,
        help="--select no-harm: the tolerated excess over the base, per scenario (default 0.05)",
    )
    a(
        "--chattering-tol",
        type=float,
        default=None,
        help="--select no-harm: also require the validation chattering (geometric mean over "
        "the scenarios, against the base's) to be at most 1 + this (default: not required)",
    )
    a(
        "--guard-shapes",
        type=int,
        default=0,
        metavar="N",
        help="--select no-harm: also guard against harm on N generated contours on the train "
        "scenarios' worlds (learn.shapes), in the validator's worst scenario only (default 0)",
    )
    a(
        "--guard-shape-seed",
        type=int,
        default=GUARD_SHAPE_SEED,
        help=f"seed of the --guard-shapes draws (default {GUARD_SHAPE_SEED}; --shapes' default "
        "is 0)",
    )
    a(
        "--guard-seeds",
        type=int,
        help="episode seeds per --guard-shapes contour (default: --eval-seeds)",
    )
    a("--checkpoint-freq", type=int, default=50_000, help="env steps between checkpoints")
    a(
        "--engine",
        default="fast",
        help="fast (where contour_env.engine.compiled supports it) or numpy",
    )
    a("--warmup-steps", type=int, default=0, help="base-controller steps first (SAC/TD3/TQC)")
    a("--warmup-noise", type=float, default=0.1, help="action noise std of the warm-up steps")
    a("--zero-init", default="auto", help="auto (residual, gains), on or off")
    a("--init-log-std", type=float, default=-1.0, help="SAC/TQC initial log-std")
    a("--torch-threads", type=int, default=1, help="torch CPU threads (default 1)")
    a("--device", default="cpu")
    a("--max-minutes", type=float, help="stop training after this wall time (then save)")
    a("--verbose", type=int, default=0, help="SB3 verbosity (1 prints its tables)")
    a("--progress-bar", action=argparse.BooleanOptionalAction, default=None)
    a("--force", action="store_true", help="replace existing run folders")
    a(
        "--export",
        nargs=2,
        metavar=("RUN_DIR", "AGENT_DIR"),
        help="instead of training: copy a run's model as a shippable agent (agents/<name>/)",
    )
    a(
        "--export-model",
        help="with --export: best (best_model.zip, default), final, or revalidated "
        "(revalidated_model.zip: python -m contour_env.learn.revalidate RUN --write-model)",
    )


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="train.py",
        description="Train one SB3 agent on the contour-tracking scenarios (see README, 'Train').",
    )
    _training_options(p.add_argument)
    _machinery_options(p.add_argument)
    return p


def _parse_kv(items: Sequence[str], what: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"{what} expects key=value, got {item!r}")
        try:
            out[key.strip()] = yamltext.load(text) if text.strip() else None
        except yamltext.DuplicateKeyError as exc:  # {a: 1, a: 2}: not text, a mistake
            raise UsageError(f"{what} {item!r}: {exc}") from None
        except yaml.YAMLError:
            out[key.strip()] = text
    return out


def _agent_env_kwargs(cfg) -> dict[str, Any]:
    """The env kwargs that define the agent's env (for config.yaml and run_agent)."""
    from contour_env.envs.env import _KWARGS

    out = {}
    for k in _KWARGS:
        if k in _NOT_AGENT_KWARGS:
            continue
        if k == "gains" and cfg.action_mode != "gains":
            continue
        v = getattr(cfg, k)
        if k == "controller" and not isinstance(v, str):
            raise UsageError("the base controller must be given by name")
        out[k] = _plain(v)
    for k in ("max_contour_error_m", "max_joint_error_rad", "max_joint_speed_rad_s"):
        if isinstance(out[k], str):  # inf
            out[k] = float(out[k])
    return out


# ====================================================================== checks
def _check_seed_options(args) -> None:
    """``--seed`` and ``--seeds`` are not both given; ``--export-model`` only with ``--export``
    (training ignored it)."""
    if args.seed is not None and args.seeds:
        seeds = " ".join(map(str, args.seeds))
        raise UsageError(
            f"give --seed or --seeds, not both: got --seed {args.seed} and --seeds {seeds}"
        )
    if args.export_model is not None:
        raise UsageError(f"--export-model {args.export_model!r} is for --export RUN_DIR AGENT_DIR")


def _seed(args) -> int:
    """``--seed`` (default 0)."""
    return 0 if args.seed is None else args.seed


def _check_device(device: str) -> None:
    """``--device`` names a torch device this machine has (``auto``: SB3 picks one)."""
    if device == "auto":
        return
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError, ValueError):
        raise UsageError(
            f"--device {device!r} is not a torch device; e.g. cpu, cuda, cuda:0, auto"
        ) from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise UsageError(f"--device {device!r}: this torch has no CUDA device; use --device cpu")
    if dev.type not in ("cpu", "cuda"):
        raise UsageError(f"--device {device!r}: train.py runs on cpu or cuda")


def _check_options(args: argparse.Namespace) -> tuple[str, type, str]:
    """The enumerated and bounded options; returns (algo, class, mode)."""
    from contour_env.envs.env import ACTION_MODES

    if args.algo is None:
        raise UsageError("--algo is required: sac, td3, ppo (tqc, recurrentppo with sb3-contrib)")
    algo = args.algo.lower()
    cls = algo_class(algo)
    if args.mode not in ACTION_MODES:
        raise UsageError(f"unknown mode {args.mode!r}; valid: {', '.join(ACTION_MODES)}")
    for opt, value, valid in (
        ("--engine", args.engine, OPTION_CHOICES["engine"]),
        ("--eval-engine", args.eval_engine, OPTION_CHOICES["eval_engine"]),
        ("--zero-init", args.zero_init, OPTION_CHOICES["zero_init"]),
        ("--select", args.select, OPTION_CHOICES["select"]),
    ):
        if value not in valid:
            raise UsageError(f"{opt} {value!r} is unknown; valid: {', '.join(valid)}")
    _check_device(args.device)
    for opt, value, lo in (
        ("--eval-freq", args.eval_freq, 0),
        ("--eval-seeds", args.eval_seeds, 0),
        ("--checkpoint-freq", args.checkpoint_freq, 0),
        ("--warmup-steps", args.warmup_steps, 0),
        ("--torch-threads", args.torch_threads, 1),
        ("--eval-first-seed", args.eval_first_seed, 0),
        ("--n-envs", args.n_envs, 1),
        ("--timesteps", args.timesteps, 0),
    ):
        if value is not None and value < lo:
            raise UsageError(f"{opt} must be >= {lo}, got {value}")
    _check_seed_options(args)
    for seed in args.seeds or [_seed(args)]:  # numpy's and SB3's seeding take [0, 2**32)
        if not 0 <= seed < 2**32:
            opt = "--seeds" if args.seeds else "--seed"
            raise UsageError(f"{opt} must be an integer in [0, 2**32 - 1], got {seed}")
    if args.select == "no-harm" and args.mode == "torque":
        raise UsageError("--select no-harm needs a base controller: --mode residual or gains")
    if not (math.isfinite(args.harm_tol) and args.harm_tol >= 0):
        raise UsageError(f"--harm-tol must be a number >= 0, got {args.harm_tol}")
    if args.chattering_tol is not None:
        if args.select != "no-harm":
            raise UsageError("--chattering-tol needs --select no-harm")
        if not (math.isfinite(args.chattering_tol) and args.chattering_tol >= 0):
            raise UsageError(f"--chattering-tol must be a number >= 0, got {args.chattering_tol}")
    if args.max_minutes is not None and not (
        math.isfinite(args.max_minutes) and args.max_minutes > 0
    ):
        raise UsageError(f"--max-minutes must be a number > 0, got {args.max_minutes}")
    if args.guard_shapes and args.select != "no-harm":
        raise UsageError("--guard-shapes guards --select no-harm's rule: give --select no-harm")
    if args.guard_seeds is not None and args.guard_seeds < 1:
        raise UsageError(f"--guard-seeds must be >= 1, got {args.guard_seeds}")
    if args.guard_seeds is not None and not args.guard_shapes:
        raise UsageError("--guard-seeds needs --guard-shapes N")
    if args.guard_shapes and args.eval_seeds == 0:
        raise UsageError("--guard-shapes guards the validation: it needs --eval-seeds > 0")
    if args.warmup_steps and algo not in OFF_POLICY:
        raise UsageError(f"--warmup-steps needs an off-policy algorithm ({', '.join(OFF_POLICY)})")
    return algo, cls, args.mode


def _chosen_suite(args: argparse.Namespace):
    """The suite of ``--suite`` (a one-line error for a bad value), or None if not given."""
    from contour_env.model.scenarios import SUITES, get_suite

    if args.suite is None:
        return None
    try:
        return get_suite(args.suite)
    except (KeyError, ValueError):
        valid = ", ".join(f"v{v}" for v in sorted(SUITES))
        raise UsageError(f"--suite {args.suite!r} is unknown; valid: {valid}") from None


def _scenarios(
    args: argparse.Namespace, notes: list[str], chosen=None
) -> tuple[list[str], list[str]]:
    """The training and validation scenarios (never a test-split one), of the splits of suite
    ``chosen`` (a ``Suite``; None: the default suite), whose scenarios they must be."""
    from contour_env.model.scenarios import SCENARIOS, SUITES, scenarios_in_split

    if args.split not in OPTION_CHOICES["split"]:
        raise UsageError(f"--split must be train or validation (never test), got {args.split!r}")
    # A test scenario of any suite version (names are unique across versions).
    test = {n for v in SUITES for n in scenarios_in_split("test", suite=v)}
    version = chosen.version if chosen is not None else None
    train = list(args.scenarios) if args.scenarios else scenarios_in_split(args.split, version)
    val = (
        list(args.val_scenarios)
        if args.val_scenarios
        else scenarios_in_split("validation", version)
    )
    for opt, names in (("--scenarios", train), ("--val-scenarios", val)):
        for n in names:
            if n not in SCENARIOS:
                near = difflib.get_close_matches(n, list(SCENARIOS), n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise UsageError(f"{opt}: unknown scenario {n!r}{hint}")
            if n in test:
                raise UsageError(f"{opt}: {n!r} is a test-split scenario; never train on it")
            if chosen is not None and n not in chosen.scenarios:
                other = [v for v, su in sorted(SUITES.items()) if n in su.scenarios]
                raise UsageError(
                    f"{opt}: {n!r} is a scenario of suite v{other[0]}, not of --suite "
                    f"v{chosen.version}"
                )
        if len(set(names)) != len(names):
            raise UsageError(f"{opt} lists a scenario twice")
    both = [n for n in val if n in train]
    if both:
        notes.append(f"validating on training scenarios: {', '.join(both)}")
    return train, val


def _shapes(args: argparse.Namespace, train: list[str]) -> dict[str, Any]:
    """``--shapes``: the generated training scenarios (name -> Scenario), on ``train``'s worlds."""
    from contour_env.learn.shapes import shape_scenarios
    from contour_env.model.scenarios import get_scenario

    if args.shape_timing != "speed" and not args.shapes:
        raise UsageError(f"--shape-timing {args.shape_timing} needs --shapes N")
    try:
        return shape_scenarios(
            [get_scenario(t) for t in train], args.shapes, args.shape_seed, args.shape_timing
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _guard_shapes(args: argparse.Namespace, train: list[str]) -> dict[str, Any]:
    """``--guard-shapes``: the validator's generated guard scenarios, on ``train``'s worlds."""
    from contour_env.learn.shapes import check_guard_seed, guard_scenarios
    from contour_env.model.scenarios import get_scenario

    try:
        if args.guard_shapes:
            shape_seed = args.shape_seed if args.shapes else None
            check_guard_seed(args.guard_shape_seed, shape_seed, "trained on (--shape-seed)")
        return guard_scenarios(
            [get_scenario(t) for t in train], args.guard_shapes, args.guard_shape_seed
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _run_suite(chosen, names: Sequence[str]):
    """The suite a run belongs to: ``chosen`` (``--suite``), else the default suite if it holds
    every scenario named, else the one suite that does (None: the names span suites)."""
    from contour_env.model.scenarios import SUITES, get_suite

    if chosen is not None:
        return chosen
    default = get_suite()
    holders = [default] + [su for su in SUITES.values() if su is not default]
    for su in holders:
        if all(n in su.scenarios for n in names):
            return su
    return None


def suite_record(suite) -> dict[str, Any] | None:
    """What a run's config.yaml (and an agent exported from it) records of its suite: the
    version, the suite's hash and file, and every scenario's hash (so a later change of any
    scenario shows)."""
    if suite is None:
        return None
    from contour_env.learn.hyperparams import REPO_ROOT

    path = Path(suite.path)
    try:
        path = path.resolve().relative_to(REPO_ROOT)
    except ValueError:
        pass
    return {
        "version": int(suite.version),
        "hash": suite.hash,
        "file": str(path),
        "scenario_hashes": {n: sc.hash for n, sc in suite.scenarios.items()},
    }


def _hyperparams(
    args, algo: str, mode: str, notes: list[str], suite: int | None = None
) -> tuple[Path, dict, bool]:
    """(the file, its entry with the overrides applied, whether the file was read); the
    default file is suite ``suite``'s own where it has one (:func:`hyperparams_file`)."""
    conf = Path(args.conf_file) if args.conf_file else hyperparams_file(algo, mode, suite)
    read = bool(args.conf_file) or conf.is_file()
    if read:
        hp_raw = load_hyperparams(conf)
    else:
        hp_raw = {}
        notes.append(f"no hyperparameter file {str(conf)!r}: SB3's defaults")
    return conf, apply_overrides(hp_raw, args.hyperparams), read


def _named_base(env_kwargs: dict[str, Any], suite: int | None = None) -> str | None:
    """Expand a shipped named configuration (CCCANTSMC-tuned) of suite version ``suite``
    (None: the default suite) into ``env_kwargs``.

    Its controller and gains go into env_kwargs explicitly, so the run does not depend on the
    file changing later; an explicit ``controller_kwargs`` entry wins. Returns the name.
    """
    from contour_env.learn.agents import named_controllers

    base_name = env_kwargs.get("controller", "CCCANTSMC")
    named = named_controllers(suite)
    if not (isinstance(base_name, str) and base_name in named):
        return None
    controller, params = named[base_name]
    given = env_kwargs.get("controller_kwargs") or {}
    if not isinstance(given, Mapping):
        raise UsageError(f"--env-kwargs controller_kwargs must be a mapping, got {given!r}")
    env_kwargs["controller"] = controller
    env_kwargs["controller_kwargs"] = {**params, **dict(given)}
    return base_name


def _env_kwargs(args, hp_raw: Mapping[str, Any], conf: Path, mode: str) -> dict[str, Any]:
    """Env kwargs: file < options < --env-kwargs (before the named base is expanded)."""
    env_kwargs = _as_mapping("env_kwargs", hp_raw.get("env_kwargs"))
    env_kwargs.pop("scenario", None)  # rl-zoo's single scenario; train.py trains on the split
    if env_kwargs.get("action_mode", mode) != mode:
        raise UsageError(
            f"{str(conf)!r}: env_kwargs action_mode {env_kwargs['action_mode']!r} != --mode {mode}"
        )
    for key, value in (
        ("controller", args.controller),
        ("residual_fraction", args.residual_fraction),
        ("agent_period", args.agent_period),
    ):
        if value is not None:
            env_kwargs[key] = value
    env_kwargs.update(_parse_kv(args.env_kwargs, "--env-kwargs"))
    env_kwargs["action_mode"] = mode
    return env_kwargs


def _env_config(env_kwargs: Mapping[str, Any], train: list[Any], val: list[str]):
    """The env configuration of the first training scenario (names or Scenario objects; every
    scenario checked)."""
    from contour_env.envs.env import make_config

    for bad in ("scenario", "engine", "render_mode"):
        if bad in env_kwargs:
            raise UsageError(f"--env-kwargs: {bad!r} is set by train.py's own options")
    try:
        cfg = make_config(scenario=train[0], **env_kwargs)
        for n in train[1:] + val:
            make_config(scenario=n, **env_kwargs)
    except ValueError as exc:
        raise UsageError(f"env kwargs: {exc}") from None
    return cfg


def _sizes(args, hp: Mapping[str, Any], train: list[str]) -> tuple[int, int]:
    """(timesteps, n_envs): the options, else the hyperparameters (one env per scenario)."""
    timesteps = args.timesteps if args.timesteps is not None else hp["n_timesteps"]
    if timesteps is None:
        raise UsageError("--timesteps is required (the hyperparameters give no n_timesteps)")
    n_envs = args.n_envs or hp["n_envs"] or len(train)
    if n_envs < len(train):
        shapes = args.shapes
        of = f", {shapes} of them --shapes" if shapes else ""
        raise UsageError(
            f"--n-envs {n_envs} is fewer than the {len(train)} training scenarios{of} "
            "(each env runs one scenario): raise --n-envs or pass fewer --scenarios"
            + (" or --shapes" if shapes else "")
        )
    return int(timesteps), int(n_envs)


def _rollout_note(cls: type, hp: Mapping[str, Any], scenarios: list[Any], period: int):
    """A warning when an on-policy rollout (``n_steps`` per env) is shorter than an episode.

    The training envs run in step: they start together and every episode lasts its scenario's
    ``ceil(n_ticks / agent_period)`` agent steps, so a rollout shorter than that holds the same
    slice of every episode, and consecutive updates see consecutive slices. PPO with 64 envs of
    75 steps learned nothing in 8 minutes where 8 or 16 envs of 600 steps did
    (docs/results_v2.md, "More envs per update")."""
    import inspect

    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    from contour_env.model.scenarios import get_scenario

    if not issubclass(cls, OnPolicyAlgorithm):  # SAC's n_steps is its n-step return
        return None
    default = inspect.signature(cls.__init__).parameters["n_steps"].default
    n_steps = int(hp["algo_kwargs"].get("n_steps", default))
    objs = [sc if not isinstance(sc, str) else get_scenario(sc) for sc in scenarios]
    lengths = {sc.name: -(-sc.n_ticks // period) for sc in objs}
    name = max(lengths, key=lengths.get)
    length = lengths[name]
    if n_steps >= length:
        return None
    if len(set(lengths.values())) == 1:
        where = "the training envs start together and run in step, so every rollout holds "
        where += f"the same {n_steps}-step slice of every episode"
    else:  # episodes of other lengths (--shapes): each scenario's envs run in step
        where = (
            f"{sum(v > n_steps for v in lengths.values())} of the {len(lengths)} training "
            "scenarios have longer episodes, and "
            "the envs of one scenario start together and run in step, so a rollout holds the "
            f"same {n_steps}-step slice of each of their episodes"
        )
    return (
        f"warning: n_steps {n_steps} is shorter than an episode ({length} agent steps of "
        f"{name}); {where}: prefer n_steps = {length} "
        "(a multiple of the episode) and more envs for a larger rollout"
    )


def _env_scenarios(args, train: list[str], n_envs: int) -> tuple[list[str], dict[str, int]]:
    """The scenario of each env (``--env-weights``: K envs per round for a scenario) and the
    weights (empty without the option)."""
    weights: dict[str, int] = {}
    for item in args.env_weights:
        name, sep, text = item.partition("=")
        if not sep or not text.strip().isdigit() or int(text) < 1:
            raise UsageError(
                f"--env-weights expects SCENARIO=K with K an integer >= 1, got {item!r}"
            )
        if name not in train:
            raise UsageError(
                f"--env-weights: {name!r} is not a training scenario; they are: {', '.join(train)}"
            )
        if name in weights:
            raise UsageError(f"--env-weights gives {name!r} twice")
        weights[name] = int(text)
    k = {n: weights.get(n, 1) for n in train}
    cycle = [n for r in range(max(k.values())) for n in train if k[n] > r]
    if weights and n_envs % len(cycle):
        raise UsageError(
            f"--n-envs {n_envs} is not a multiple of the {len(cycle)} envs of one round of "
            "--env-weights (one env per scenario and round, K for a weighted one)"
        )
    return [cycle[i % len(cycle)] for i in range(n_envs)], weights


def _check_resumed_run(resume: Path, algo: str, mode: str) -> None:
    """The run that saved ``resume`` (its ``config.yaml``, in the checkpoint's folder or the one
    above, as a run folder lays them out) trained the same algorithm in the same action mode;
    a checkpoint without one is checked when it loads."""
    for folder in (resume.parent, resume.parent.parent):
        cfg_file = folder / "config.yaml"
        if cfg_file.is_file():
            break
    else:
        return
    try:
        cfg = yaml.safe_load(cfg_file.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return
    if not isinstance(cfg, dict):
        return
    was = {"algo": cfg.get("algo"), "mode": cfg.get("mode")}
    for key, now, flag in (("algo", algo, "--algo"), ("mode", mode, "--mode")):
        if was[key] is not None and was[key] != now:
            raise UsageError(
                f"--resume {str(resume)!r}: its run ({str(cfg_file)!r}) trained {key} "
                f"{was[key]!r}, this one {flag} {now!r}; resume it with {flag} {was[key]}"
            )


def _run_folders(args, algo: str, mode: str) -> tuple[list[int], str, list[Path], Path | None]:
    """(seeds, run name, one folder per seed, the checkpoint to resume or None)."""
    seeds = list(args.seeds) if args.seeds else [_seed(args)]
    if len(set(seeds)) != len(seeds):
        raise UsageError("--seeds lists a seed twice")
    name = f"{algo}_{mode}" if args.name is None else args.name
    if not re.fullmatch(r"[A-Za-z0-9_.+-]+", name):
        raise UsageError(f"--name {name!r}: use letters, digits and _ . + - only")
    blocker = file_in_the_way(args.out)
    if blocker is not None:
        where = "" if blocker == Path(args.out) else f": {str(blocker)!r}"
        raise UsageError(
            f"--out {args.out!r}{where} is a file; expected the folder of the run folders"
        )
    denied = unwritable(args.out)
    if denied is not None:
        raise UsageError(f"--out {args.out!r}: {str(denied[0])!r} cannot be written ({denied[1]})")
    folders = [Path(args.out) / f"{name}_seed{s}" for s in seeds]
    resume = Path(args.resume) if args.resume else None
    if resume is not None:
        if not resume.is_file() or resume.suffix != ".zip":
            raise UsageError(f"--resume {str(resume)!r}: no such model .zip")
        if len(seeds) > 1:
            raise UsageError("--resume continues one run: give one --seed")
        _check_resumed_run(resume, algo, mode)
    for f in folders:
        if f.exists() and not args.force:
            raise UsageError(f"run folder {str(f)!r} exists; pass --force to replace it")
        problem = replace_problem(f, _RUN_MARKERS, "a run folder")
        if problem is not None:
            raise UsageError(f"run folder {str(f)!r}: {problem}")
        if f.exists() and resume is not None and resume.resolve().is_relative_to(f.resolve()):
            raise UsageError(
                f"--resume {str(resume)!r} lies in {str(f)!r}, which --force would delete: "
                "give the resumed run another --name"
            )
    return seeds, name, folders, resume


# ====================================================================== prepare
def prepare(args: argparse.Namespace) -> dict[str, Any]:
    """Validate every argument and resolve the settings (nothing is built or written)."""
    algo, cls, mode = _check_options(args)
    notes: list[str] = []
    chosen = _chosen_suite(args)
    train, val = _scenarios(args, notes, chosen)
    suite = _run_suite(chosen, train + val)
    shapes = _shapes(args, train)
    guard = _guard_shapes(args, train)
    train = train + list(shapes)
    version = suite.version if suite is not None else None
    conf, hp_raw, conf_read = _hyperparams(args, algo, mode, notes, version)
    env_kwargs = _env_kwargs(args, hp_raw, conf, mode)
    base = _named_base(env_kwargs, version)
    if args.reward_scale not in OPTION_CHOICES["reward_scale"]:
        raise UsageError(f"--reward-scale {args.reward_scale!r} is unknown; valid: none, base")
    cfg = _env_config(env_kwargs, [shapes.get(n, n) for n in train], val)
    agent_kwargs = _agent_env_kwargs(cfg)
    act_dim = 2 if mode != "gains" else len(cfg.gains)
    hp = resolve_hyperparams(algo, cls, hp_raw, act_dim)
    timesteps, n_envs = _sizes(args, hp, train)
    note = _rollout_note(cls, hp, [shapes.get(n, n) for n in train], cfg.agent_period)
    if note is not None:
        notes.append(note)
    env_scenarios, env_weights = _env_scenarios(args, train, n_envs)
    seeds, name, folders, resume = _run_folders(args, algo, mode)
    q0_spread = args.q0_spread
    if q0_spread is not None and not (0 <= q0_spread <= 1.0):
        raise UsageError(f"--q0-spread must lie in [0, 1] rad, got {q0_spread}")
    zero = args.zero_init == "on" or (args.zero_init == "auto" and mode in ("residual", "gains"))
    return {
        "algo": algo,
        "cls": cls,
        "mode": mode,
        "train": train,
        "shapes": shapes,
        "shape_seed": args.shape_seed,
        "shape_timing": args.shape_timing,
        "guard": guard,
        "guard_seeds": args.eval_seeds if args.guard_seeds is None else args.guard_seeds,
        "val": val,
        "hp_raw": hp_raw,
        "hp": hp,
        "conf_file": str(conf) if conf_read else None,
        "env_kwargs": agent_kwargs,
        "timesteps": timesteps,
        "n_envs": n_envs,
        "env_scenarios": env_scenarios,
        "env_weights": env_weights,
        "seeds": seeds,
        "name": name,
        "folders": folders,
        "resume": resume,
        "zero_init": zero,
        "notes": notes,
        "base": base,
        "q0_spread": q0_spread,
        "suite": suite_record(suite),
    }
