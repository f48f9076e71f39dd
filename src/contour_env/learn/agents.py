"""Policies acting in the env: SB3 models, Python objects with ``predict``, and the controllers.

An *agent* is anything with SB3's ``predict(observation, state=None, episode_start=None,
deterministic=True) -> (action, state)`` plus the env keyword arguments it was trained with
(action mode, base controller, agent period, observation features, ...):

* a safe agent folder (``agent.yaml``, ``policy.safetensors`` and, if training normalised
  observations, ``obs_norm.safetensors``; :mod:`contour_env.learn.safe_agent`), given as the
  folder or its ``agent.yaml``: plain data only, loaded by default;
* an SB3 model file ``.../model.zip`` with a ``config.yaml`` beside it holding
  ``algo`` (``sac``, ``td3``, ``ppo``, or an sb3-contrib one) and ``env_kwargs``
  (and, if training normalised observations, ``vecnormalize.pkl`` beside it too), or an
  rl-baselines3-zoo run folder (``logs/ppo/ContourTracking-v0_1``: its ``<env>.zip``, with
  ``<env>/args.yml`` for the env kwargs, read by a safe YAML loader; :mod:`.zoo`);
* ``module:attribute`` naming a Python object with ``predict`` and an ``env_kwargs`` dict.

The last two run code from the agent's files (SB3 unpickles fields of the zip's ``data``, and
the ``.pkl`` is a pickle) or its module, so they load only with ``trust_agent_code=True``
(``--trust-agent-code`` on the command lines); without it they raise
:class:`UntrustedAgentError`, one line saying how to convert the file
(``python train/train.py --convert PATH``).

:class:`ControllerPolicy` wraps a classical controller the same way: in residual mode on that
controller as the base, with a zero residual, so the env runs exactly the controller and
evaluation treats every method alike (a test checks it scores the same as the controller run
directly).

:func:`run_agent` runs one agent on one scenario for a list of episode seeds, as one batch,
with the env's failure bounds lifted (episodes run their full length like the classical
controllers'), and returns the same :class:`~contour_env.engine.numpy_sim.SimResult` as a classical
run.
SB3 models and safe agents act through :class:`~contour_env.learn.safe_agent.RowwisePredictor`:
one observation at a time, so that an episode's actions depend on its own observations only,
not on the batch it runs in.
"""

from __future__ import annotations

import importlib
import importlib.util
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from contour_env.control.named import NAMED_CONTROLLER_FILES, named_controllers
from contour_env.engine.numpy_sim import SimResult, check_record, check_seeds
from contour_env.learn.safe_agent import (
    AGENT_FILE,
    RowwisePredictor,
    check_safe_agent,
    eval_env_kwargs,
    load_safe_agent,
    rowwise,
)
from contour_env.learn.zoo import find_zoo_run
from contour_env.model.scenarios import Scenario, get_scenario

__all__ = [
    "AgentRun",
    "ControllerPolicy",
    "RowwisePredictor",
    "UntrustedAgentError",
    "agent_files",
    "load_agent_config",
    "load_policy",
    "named_controllers",
    "rowwise",
    "run_agent",
    "SB3_ALGOS",
]

SB3_ALGOS = ("sac", "td3", "ppo", "a2c", "ddpg", "tqc", "recurrentppo", "crossq")

REPO_ROOT = Path(__file__).resolve().parents[3]
AGENTS_DIR = REPO_ROOT / "agents"
# Shipped controller configurations (CCCANTSMC-tuned) live below the env, in control.named, so
# the env resolves controller="CCCANTSMC-tuned" itself; re-exported here for learn/ and bench/.
_REEXPORTED = (NAMED_CONTROLLER_FILES, named_controllers)


def _check_controller(controller: Any, params: dict[str, Any]) -> None:
    """Refuse now, in one line, a controller name or parameters the env would refuse later: it
    builds the controller, with these parameters, on the paper scenario's nominal arm. A
    ``Controller`` instance is taken as it is (the env copies it; its parameters are its own)."""
    from contour_env.control.laws import Controller, make_controller
    from contour_env.model.plant import TwoLinkArm

    if isinstance(controller, Controller):
        if params:
            raise ValueError(
                f"controller parameters {sorted(params)} apply to a controller name, not to the "
                f"Controller instance {controller!r}"
            )
        return
    if not isinstance(controller, str):
        raise ValueError(
            f"controller must be a controller name or a Controller, got {controller!r}"
        )
    paper = get_scenario("paper")
    make_controller(controller, TwoLinkArm(paper.params), paper.dt, **params)


class ControllerPolicy:
    """A classical controller as a policy: zero residual on that controller in the env."""

    def __init__(self, controller: str = "CCCANTSMC", **controller_kwargs: Any) -> None:
        _check_controller(controller, controller_kwargs)
        self.controller = controller
        self.env_kwargs = {
            "action_mode": "residual",
            "controller": controller,
            "controller_kwargs": dict(controller_kwargs),
        }
        self.name = f"{controller}-policy"

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        shape = (2,) if obs.ndim == 1 else (obs.shape[0], 2)
        return np.zeros(shape, dtype=np.float32), state


#: v0.1's flat module paths, for ``module:object`` agent specs written before v0.2 moved them
#: into subpackages (``contour_env.agents:CCCANTSMC_POLICY`` keeps working).
MOVED_MODULES = {
    "contour_env.agents": "contour_env.learn.agents",
    "contour_env.controllers": "contour_env.control.laws",
    "contour_env.plant": "contour_env.model.plant",
    "contour_env.env": "contour_env.envs.env",
}


def _import_object(spec: str) -> Any:
    mod, _, attr = spec.partition(":")
    mod = MOVED_MODULES.get(mod, mod)
    try:
        obj = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"agent {spec!r}: cannot import it ({exc})") from None
    if not hasattr(obj, "predict"):
        raise ValueError(f"agent {spec!r} has no predict() method")
    return obj


class UntrustedAgentError(ValueError):
    """An agent whose loading would run code from its files, without ``trust_agent_code``."""


TRUST_FLAG = "--trust-agent-code"


def _refuse(path: str, what: str, convertible: bool = True) -> UntrustedAgentError:
    how = (
        f"convert it once where you trust it (python train/train.py --convert {path}) and "
        "score the safe folder, or pass "
        if convertible
        else "pass "
    )
    return UntrustedAgentError(
        f"agent {path!r} is {what}, and loading it runs code from it; {how}{TRUST_FLAG} "
        "only if you trust its author"
    )


def _resolve_agent_path(path: str) -> Path:
    """A folder stands for its ``agent.yaml`` (the safe format), else its ``model.zip``, else
    (an rl-baselines3-zoo run folder, :mod:`contour_env.learn.zoo`) its ``<env>.zip``."""
    p = Path(path)
    if p.is_dir():
        for name in (AGENT_FILE, "model.zip"):
            if (p / name).is_file():
                return p / name
        zoo = find_zoo_run(p)
        if zoo is not None:
            return zoo.model
        raise ValueError(
            f"agent folder {path!r} has no {AGENT_FILE} (nor a model.zip, nor a zoo run's "
            "<env>.zip with <env>/args.yml)"
        )
    return p


def load_agent_config(path: str, trust_agent_code: bool = False) -> dict:
    """The agent's configuration: ``name``, ``algo``, ``env_kwargs`` (and ``base`` and ``safe``,
    its ``agent.yaml``, for a safe agent; ``object`` for a Python object).

    A safe agent (a folder or ``agent.yaml``) is checked here
    (:func:`~contour_env.learn.safe_agent.check_safe_agent`), so a bad file fails before
    anything is scored. An SB3 ``.zip``, a ``.pkl`` or a ``module:object``
    raises :class:`UntrustedAgentError` unless ``trust_agent_code``.
    """
    p = _resolve_agent_path(path)
    if not p.exists() and ":" in path:
        if not trust_agent_code:
            raise _refuse(path, "a module:object spec", convertible=False)
        obj = _import_object(path)
        kwargs = getattr(obj, "env_kwargs", None)
        if not isinstance(kwargs, dict):
            raise ValueError(f"agent {path!r} has no env_kwargs dict (the env it acts in)")
        return {
            "name": getattr(obj, "name", path),
            "algo": None,
            "env_kwargs": kwargs,
            "object": obj,
        }
    if not p.exists():
        raise ValueError(f"agent file {path!r} does not exist")
    if p.suffix in (".yaml", ".yml"):
        # Checked in full but for the weights' shapes, which load_policy checks when it builds
        # the policy: no torch computation here, before the leaderboard forks its workers.
        spec = check_safe_agent(p)["spec"]
        cfg = {"name": str(spec["name"]), "algo": spec["algo"], "env_kwargs": spec["env_kwargs"]}
        if spec.get("base") is not None:
            cfg["base"] = _check_base(spec["base"], p)
        cfg["safe"] = str(p)
        return cfg
    if p.suffix in (".zip", ".pkl") and not trust_agent_code:
        raise _refuse(str(p), "an SB3 model file" if p.suffix == ".zip" else "a pickle")
    if p.suffix != ".zip":
        raise ValueError(
            f"agent file {path!r}: expected a safe agent folder or {AGENT_FILE}, an SB3 model "
            ".zip or module:object"
        )
    cfg_file = p.parent / "config.yaml"
    zoo = None if cfg_file.exists() else find_zoo_run(p)
    if zoo is not None:  # an rl-baselines3-zoo run: args.yml and config.yml, read safely
        cfg = {**zoo.config(), "vecnormalize": str(zoo.vecnormalize or "") or None}
        cfg["zoo_args"] = str(zoo.params_dir / "args.yml")
        if cfg["algo"] not in SB3_ALGOS:
            raise ValueError(f"zoo run {path!r}: algo {cfg['algo']!r} is not one of {SB3_ALGOS}")
        return cfg
    if not cfg_file.exists():
        raise ValueError(
            f"agent {path!r}: no config.yaml beside it (it names the algorithm and env kwargs)"
        )
    cfg = yaml.safe_load(cfg_file.read_text()) or {}
    algo = str(cfg.get("algo", "")).lower()
    if algo not in SB3_ALGOS:
        raise ValueError(f"agent {path!r}: config.yaml algo {algo!r} is not one of {SB3_ALGOS}")
    cfg.setdefault("name", p.parent.name)
    cfg.setdefault("env_kwargs", {})
    return cfg


def _check_base(base: str, path: Path) -> str:
    """A safe agent's ``base``: a classical controller or a shipped tuned one (any suite's),
    the methods a leaderboard scores; a name of no method would leave its do-no-harm check
    without a reference, and the board would show no harm."""
    from contour_env.control.laws import CONTROLLERS
    from contour_env.control.named import NAMED_CONTROLLER_FILES_BY_SUITE

    known = list(CONTROLLERS)
    for suite in NAMED_CONTROLLER_FILES_BY_SUITE:
        known += [n for n in named_controllers(suite) if n not in known]
    if base not in known:
        raise ValueError(
            f"agent file {str(path)!r}: base {base!r} names no method the board scores; "
            f"expected one of {', '.join(known)}"
        )
    return base


def agent_files(path: str) -> list[Path]:
    """Every file scoring the agent ``path`` reads (for the provenance's sha256): a safe
    agent's three, an SB3 model's zip, config.yaml and vecnormalize.pkl, a ``module:object``'s
    module source."""
    p = _resolve_agent_path(path)
    if not p.exists() and ":" in path:
        mod = MOVED_MODULES.get(path.partition(":")[0], path.partition(":")[0])
        spec = importlib.util.find_spec(mod)
        origin = getattr(spec, "origin", None)
        return [Path(origin)] if origin and Path(origin).is_file() else []
    if p.suffix in (".yaml", ".yml"):
        from contour_env.learn.safe_agent import read_spec

        spec = read_spec(p)
        names = [(spec.get(k) or {}).get("file") for k in ("weights", "normalize")]
        return [p] + [p.parent / n for n in names if isinstance(n, str)]
    zoo = None if (p.parent / "config.yaml").exists() else find_zoo_run(p)
    if zoo is not None:
        return zoo.files()
    files = [p, p.parent / "config.yaml", p.parent / "vecnormalize.pkl"]
    return [f for f in files if f.is_file()]


def load_policy(path: str, cfg: dict, trust_agent_code: bool = False):
    """The object with ``predict`` and, if any, the observation normaliser (``normalize_obs``:
    a safe agent's :class:`~contour_env.learn.safe_agent.ObsNormalizer`, or an SB3 model's
    VecNormalize)."""
    if cfg.get("object") is not None:
        return cfg["object"], None
    if cfg.get("safe"):
        agent = load_safe_agent(cfg["safe"])
        return agent, agent.normalizer
    if not trust_agent_code:
        raise _refuse(str(path), "an SB3 model file")
    algo = cfg["algo"]
    if algo in ("tqc", "recurrentppo", "crossq"):
        mod = importlib.import_module("sb3_contrib")
        cls = getattr(mod, {"tqc": "TQC", "recurrentppo": "RecurrentPPO", "crossq": "CrossQ"}[algo])
    else:
        mod = importlib.import_module("stable_baselines3")
        cls = getattr(mod, algo.upper())
    try:
        model = rowwise(cls.load(path, device="cpu"))
    except Exception as exc:  # noqa: BLE001 - an unreadable model file is one line
        msg = " ".join(str(exc).split())[:200]
        raise ValueError(
            f"agent {str(path)!r} is not a readable SB3 model file ({type(exc).__name__}: {msg})"
        ) from None
    norm = None
    stats = Path(cfg.get("vecnormalize") or Path(path).parent / "vecnormalize.pkl")  # zoo: own
    if stats.exists():
        with open(stats, "rb") as f:
            norm = pickle.load(f)
    return model, norm


def _kwargs_source(cfg: dict) -> str:
    """Where an agent's ``env_kwargs`` were read from, as the end of a message asking to check
    them."""
    if cfg.get("object") is not None or "algo" not in cfg:
        return "the object's env_kwargs"
    if cfg.get("safe"):
        return f"env_kwargs in its {Path(cfg['safe']).name}"
    if cfg.get("zoo_args"):
        return f"env_kwargs in its zoo run's {cfg['zoo_args']}"
    return "env_kwargs in its config.yaml"


def _check_spaces(policy, obs_dim: int, act_dim: int, name: str, cfg: dict) -> None:
    obs_space = getattr(policy, "observation_space", None)
    act_space = getattr(policy, "action_space", None)
    where = _kwargs_source(cfg)
    if obs_space is not None and tuple(obs_space.shape) != (obs_dim,):
        raise ValueError(
            f"agent {name!r} expects observations of shape {tuple(obs_space.shape)}, "
            f"the env gives ({obs_dim},): check {where}"
        )
    if act_space is not None and tuple(act_space.shape) != (act_dim,):
        raise ValueError(
            f"agent {name!r} gives actions of shape {tuple(act_space.shape)}, "
            f"the env expects ({act_dim},): check {where}"
        )


class AgentRun(NamedTuple):
    """What :func:`run_agent` returns: a named tuple, so ``result, share = run_agent(...)``
    unpacks as before.

    Attributes:
        result: the :class:`~contour_env.engine.numpy_sim.SimResult` of the batch, as a
            classical run gives: ``metrics`` (name -> one value per episode, in seed order),
            ``trajectories`` (with ``record=True``, else None), ``seeds``, ``diverged``.
        residual_share: one value per episode: the RMS of the agent's residual torque (as
            commanded, after the dead zone) over the RMS of the applied torque; NaN outside
            residual mode.
    """

    result: SimResult
    residual_share: np.ndarray

    @property
    def metrics(self) -> dict[str, np.ndarray]:
        """``result.metrics``."""
        return self.result.metrics


def _policy_of(path_or_policy, trust_agent_code: bool):
    """``(policy, obs normaliser or None, config, name)`` of an agent path or policy object."""
    if isinstance(path_or_policy, (str, Path)):
        cfg = load_agent_config(str(path_or_policy), trust_agent_code)
        policy, norm = load_policy(
            str(_resolve_agent_path(str(path_or_policy))), cfg, trust_agent_code
        )
        return policy, norm, cfg, cfg["name"]
    if not callable(getattr(path_or_policy, "predict", None)):
        raise ValueError(
            "agent must be an agent path (a folder or a file, str or Path) or an object with "
            f"predict() and an env_kwargs dict, got {path_or_policy!r}"
        )
    kwargs = getattr(path_or_policy, "env_kwargs", None)
    if not isinstance(kwargs, Mapping):
        raise ValueError(
            f"agent {path_or_policy!r} has no env_kwargs dict (the env it acts in), got {kwargs!r}"
        )
    cfg = {"env_kwargs": dict(kwargs)}
    name = getattr(path_or_policy, "name", type(path_or_policy).__name__)
    return path_or_policy, None, cfg, name


def _drive(policy, norm, core, ecfg, seeds: list[int], name: str = "agent"):
    """Step the batch with the policy's deterministic actions until every episode ends;
    returns ``(sim, per-episode sum of squared residual torque x ticks, ticks run)``: the
    batch's simulator (taken at reset; the core lets go of it when the episodes end). A
    ``ValueError`` of the policy's ``predict`` (SB3's distribution refusing a NaN mean) is
    one line naming the agent ``name`` and the tick."""
    from contour_env.envs.config import residual_bound
    from contour_env.envs.env import residual_action

    n = len(seeds)
    slots = np.arange(n)
    batch = core.reset(slots, seeds)
    sim = core._cohort[0].sim
    obs = batch.obs
    state, start = None, np.ones(n, dtype=bool)
    res_sq = np.zeros(n)
    ticks = 0
    done = np.zeros(n, dtype=bool)
    bound = residual_bound(ecfg, core._cohort[0].scale)
    while not done.all():
        # While every episode runs (the usual case: all end together) the whole arrays stand
        # for their live rows: the same values, without a boolean mask's copies each step.
        every = not done.any()
        live = ~done
        o = norm.normalize_obs(obs) if norm is not None else obs
        try:
            action, state = policy.predict(o, state=state, episode_start=start, deterministic=True)
        except ValueError as exc:
            msg = " ".join(str(exc).split())[:300]
            raise ValueError(f"agent {name!r}: no action at tick {sim.k}: {msg}") from None
        action = np.clip(np.asarray(action, dtype=float).reshape(n, core.act_dim), -1.0, 1.0)
        start = np.zeros(n, dtype=bool)
        n_t = min(ecfg.agent_period, sim.n_ticks - sim.k)
        act = action if every else action[live]
        if ecfg.action_mode == "residual":
            u = residual_action(act, ecfg.residual_deadzone)
            sq = (u * (bound if every else bound[live])) ** 2
            mean_sq = np.add.reduce(sq, axis=1) / sq.shape[1]  # np.mean(sq, axis=1), bitwise
            if every:
                res_sq += n_t * mean_sq
            else:
                res_sq[live] += n_t * mean_sq
        ticks += n_t
        batch = core.step(slots if every else slots[live], act)
        ended = batch.terminated | batch.truncated
        if every:
            obs, done = batch.obs.astype(obs.dtype), ended
        else:
            obs = obs.copy()
            obs[live] = batch.obs
            done[live] = ended
    return sim, res_sq, ticks


def _finish_neutral(sim, action_mode: str, n: int) -> int:
    """Run the ticks left (``n`` episodes) with a neutral action; returns how many."""
    # An episode that failed early (the env's joint-range bound, which evaluation cannot lift)
    # is finished with a neutral action (zero residual: the base controller; zero gains
    # change; zero torque in torque mode), so every episode is scored over its full length
    # like the classical controllers' runs.
    ticks = 0
    while not sim.done:
        if action_mode == "torque":
            sim.tick(torque_override=np.zeros((n, 2)))
        else:
            if action_mode == "gains":
                sim.controller.set_gain_scale({})
            sim.tick()
        ticks += 1
    return ticks


def run_agent(
    path_or_policy,
    scenario: str | Scenario,
    seeds,
    record: bool = False,
    engine: str = "auto",
    trust_agent_code: bool = False,
) -> AgentRun:
    """Run the agent on ``scenario`` for the episode ``seeds`` (one batch).

    ``path_or_policy``: an agent path (see :func:`load_agent_config`; an SB3 ``.zip`` or a
    ``module:object`` needs ``trust_agent_code``) or an object with ``predict`` and
    ``env_kwargs``. ``scenario``: what the env accepts, a registered name (e.g. ``"tri_loe"``)
    or a :class:`Scenario`; an unknown name raises ValueError listing the valid ones.

    ``engine``: "auto" uses the compiled simulator where it supports the scenario and the
    base controller (as the leaderboard's classical runs do), else numpy.

    Actions outside [-1, 1] are clipped, as the env clips them. Returns an :class:`AgentRun`
    ``(result, residual_share)``.
    """
    from contour_env.envs.env import BatchCore, make_config

    scenario = get_scenario(scenario)
    seeds = check_seeds(seeds)
    record = check_record(record)
    policy, norm, cfg, name = _policy_of(path_or_policy, trust_agent_code)
    kwargs = eval_env_kwargs(path_or_policy, cfg, engine)
    ecfg = make_config(scenario=scenario, **kwargs)
    n = len(seeds)
    core = BatchCore(n, ecfg, record=record)
    _check_spaces(policy, core.obs_dim, core.act_dim, name, cfg)
    sim, res_sq, ticks = _drive(policy, norm, core, ecfg, seeds, str(name))
    ticks += _finish_neutral(sim, ecfg.action_mode, n)
    result = sim.result()
    share = np.full(n, np.nan)
    if ecfg.action_mode == "residual":
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.sqrt(res_sq / ticks) / result.metrics["torque_rms"]
    return AgentRun(result, share)


#: The classical controllers as policies, for ``--agent contour_env.learn.agents:CCCANTSMC_POLICY``.
PID_POLICY = ControllerPolicy("PID")
NTSMC_POLICY = ControllerPolicy("NTSMC")
ANTSMC_POLICY = ControllerPolicy("ANTSMC")
CCCANTSMC_POLICY = ControllerPolicy("CCCANTSMC")
