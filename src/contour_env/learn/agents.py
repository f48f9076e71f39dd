"""Policies acting in the env: SB3 models, Python objects with ``predict``, and the controllers.

An *agent* is anything with SB3's ``predict(observation, state=None, episode_start=None,
deterministic=True) -> (action, state)`` plus the env keyword arguments it was trained with
(action mode, base controller, agent period, observation features, ...):

* an SB3 model file ``.../model.zip`` with a ``config.yaml`` beside it holding
  ``algo`` (``sac``, ``td3``, ``ppo``, or an sb3-contrib one) and ``env_kwargs``
  (and, if training normalised observations, ``vecnormalize.pkl`` beside it too);
* ``module:attribute`` naming a Python object with ``predict`` and an ``env_kwargs`` dict.

:class:`ControllerPolicy` wraps a classical controller the same way: in residual mode on that
controller as the base, with a zero residual, so the env runs exactly the controller and
evaluation treats every method alike (a test checks it scores the same as the controller run
directly).

:func:`run_agent` runs one agent on one scenario for a list of episode seeds, as one batch,
with the env's failure bounds lifted (episodes run their full length like the classical
controllers'), and returns the same :class:`~contour_env.engine.numpy_sim.SimResult` as a classical
run.
SB3 models act through :class:`RowwisePredictor`: one observation at a time, so that an
episode's actions depend on its own observations only, not on the batch it runs in.
"""

from __future__ import annotations

import importlib
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from contour_env.model.scenarios import Scenario

__all__ = [
    "ControllerPolicy",
    "RowwisePredictor",
    "load_agent_config",
    "load_policy",
    "named_controllers",
    "run_agent",
    "SB3_ALGOS",
]

SB3_ALGOS = ("sac", "td3", "ppo", "a2c", "ddpg", "tqc", "recurrentppo", "crossq")

REPO_ROOT = Path(__file__).resolve().parents[3]
AGENTS_DIR = REPO_ROOT / "agents"
#: Shipped controller configurations: a YAML with ``name``, ``controller`` and ``params``.
NAMED_CONTROLLER_FILES = (AGENTS_DIR / "cccantsmc_tuned.yaml",)


def named_controllers() -> dict[str, tuple[str, dict[str, Any]]]:
    """Shipped named controller configurations: name -> (controller, params).

    ``CCCANTSMC-tuned`` (``agents/cccantsmc_tuned.yaml``, written by
    ``train/tune_cccantsmc.py``) is CCCANTSMC with the gains of the Optuna search.
    """
    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for f in NAMED_CONTROLLER_FILES:
        if f.is_file():
            cfg = yaml.safe_load(f.read_text()) or {}
            if cfg.get("name"):
                out[str(cfg["name"])] = (
                    str(cfg.get("controller", "CCCANTSMC")),
                    dict(cfg.get("params") or {}),
                )
    return out


class ControllerPolicy:
    """A classical controller as a policy: zero residual on that controller in the env."""

    def __init__(self, controller: str = "CCCANTSMC", **controller_kwargs: Any) -> None:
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


def load_agent_config(path: str) -> dict:
    """The agent's configuration: ``name``, ``algo``, ``env_kwargs`` (and ``object``)."""
    p = Path(path)
    if not p.exists() and ":" in path:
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
    if p.suffix != ".zip":
        raise ValueError(f"agent file {path!r}: expected an SB3 model .zip or module:object")
    cfg_file = p.parent / "config.yaml"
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


class RowwisePredictor:
    """An SB3 model's ``predict``, evaluated one observation at a time.

    A batched float32 matrix product rounds a row differently with the size of the batch
    (last-bit differences, ~1e-7 in the action), and chaotic faulted episodes amplify that:
    with the batched ``predict`` one ``tri_stuck`` episode of a residual agent scored 131.8 mm
    in a batch of 10 seeds and 159.0 mm in a batch of 50. Row by row, an episode is the same
    whatever episodes run beside it, as the classical controllers' episodes are. The actions
    are post-processed as SB3's ``BasePolicy.predict`` does (unscaled when the policy squashes,
    else clipped to the action space). Recurrent policies keep the model's own (batched)
    ``predict``: use :func:`rowwise` to choose.
    """

    def __init__(self, model) -> None:
        self.model = model
        self.policy = model.policy
        self.observation_space = model.observation_space
        self.action_space = model.action_space

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        import torch as th
        from gymnasium import spaces

        pol = self.policy
        pol.set_training_mode(False)
        obs = np.asarray(observation)
        single = obs.ndim == len(self.observation_space.shape)
        obs_t, _ = pol.obs_to_tensor(obs[None] if single else obs)
        with th.no_grad():
            rows = [
                pol._predict(obs_t[i : i + 1], deterministic=deterministic)
                for i in range(len(obs_t))
            ]
        actions = th.cat(rows).cpu().numpy().reshape((-1, *self.action_space.shape))
        if isinstance(self.action_space, spaces.Box):
            if pol.squash_output:
                actions = pol.unscale_action(actions)
            else:
                actions = np.clip(actions, self.action_space.low, self.action_space.high)
        return (actions[0] if single else actions), state


def rowwise(model):
    """``model`` as a :class:`RowwisePredictor` where that applies (a non-recurrent SB3 model
    with a Box observation space, as this env's), else ``model`` itself."""
    from gymnasium import spaces
    from stable_baselines3.common.policies import BasePolicy

    pol = getattr(model, "policy", None)
    if (
        not isinstance(pol, BasePolicy)
        or type(pol).__name__.startswith("Recurrent")
        or not isinstance(getattr(model, "observation_space", None), spaces.Box)
    ):
        return model
    return RowwisePredictor(model)


def load_policy(path: str, cfg: dict):
    """The object with ``predict`` and, if any, the VecNormalize statistics."""
    if cfg.get("object") is not None:
        return cfg["object"], None
    algo = cfg["algo"]
    if algo in ("tqc", "recurrentppo", "crossq"):
        mod = importlib.import_module("sb3_contrib")
        cls = getattr(mod, {"tqc": "TQC", "recurrentppo": "RecurrentPPO", "crossq": "CrossQ"}[algo])
    else:
        mod = importlib.import_module("stable_baselines3")
        cls = getattr(mod, algo.upper())
    model = rowwise(cls.load(path, device="cpu"))
    norm = None
    stats = Path(path).parent / "vecnormalize.pkl"
    if stats.exists():
        with open(stats, "rb") as f:
            norm = pickle.load(f)
    return model, norm


def _check_spaces(policy, obs_dim: int, act_dim: int, name: str) -> None:
    obs_space = getattr(policy, "observation_space", None)
    act_space = getattr(policy, "action_space", None)
    if obs_space is not None and tuple(obs_space.shape) != (obs_dim,):
        raise ValueError(
            f"agent {name!r} expects observations of shape {tuple(obs_space.shape)}, "
            f"the env gives ({obs_dim},): check env_kwargs in its config.yaml"
        )
    if act_space is not None and tuple(act_space.shape) != (act_dim,):
        raise ValueError(
            f"agent {name!r} gives actions of shape {tuple(act_space.shape)}, "
            f"the env expects ({act_dim},): check env_kwargs in its config.yaml"
        )


def run_agent(
    path_or_policy, scenario: Scenario, seeds, record: bool = False, engine: str = "auto"
):
    """Run the agent on ``scenario`` for the episode ``seeds`` (one batch).

    ``engine``: "auto" uses the compiled simulator where it supports the scenario and the
    base controller (as the leaderboard's classical runs do), else numpy.

    Returns ``(SimResult, residual_share)``; ``residual_share`` (one per episode) is the RMS of
    the agent's residual torque (as commanded, after the dead zone) over the RMS of the applied
    torque (NaN outside residual mode).
    """
    from contour_env.envs.env import BatchCore, make_config, residual_action

    if isinstance(path_or_policy, (str, Path)):
        cfg = load_agent_config(str(path_or_policy))
        policy, norm = load_policy(str(path_or_policy), cfg)
        name = cfg["name"]
    else:
        policy, norm = path_or_policy, None
        cfg = {"env_kwargs": dict(path_or_policy.env_kwargs)}
        name = getattr(policy, "name", type(policy).__name__)
    kwargs = dict(cfg["env_kwargs"])
    if isinstance(path_or_policy, (str, Path)) and "object" not in cfg:
        from contour_env.envs.config import LEGACY_AGENT_OBSERVE

        kwargs.setdefault("observe", LEGACY_AGENT_OBSERVE)  # files from before the option
    kwargs.pop("scenario", None)
    kwargs.pop("render_mode", None)
    # Evaluation runs every episode to its end, like the classical controllers' runs.
    kwargs.update(
        max_contour_error_m=np.inf, max_joint_error_rad=np.inf, max_joint_speed_rad_s=np.inf
    )
    if engine == "auto":
        from contour_env.engine import compiled as fast

        probe = make_config(scenario=scenario, **kwargs)
        engine = "fast" if fast.supports(scenario, probe.make_controller()) else "numpy"
    kwargs["engine"] = engine
    ecfg = make_config(scenario=scenario, **kwargs)
    seeds = [int(s) for s in seeds]
    n = len(seeds)
    core = BatchCore(n, ecfg, record=record)
    _check_spaces(policy, core.obs_dim, core.act_dim, name)
    slots = np.arange(n)
    batch = core.reset(slots, seeds)
    sim = core._cohort[0].sim
    obs = batch.obs
    state, start = None, np.ones(n, dtype=bool)
    res_sq = np.zeros(n)
    ticks = 0
    done = np.zeros(n, dtype=bool)
    bound = ecfg.residual_fraction * core._cohort[0].scale
    while not np.all(done):
        live = ~done
        o = norm.normalize_obs(obs) if norm is not None else obs
        action, state = policy.predict(o, state=state, episode_start=start, deterministic=True)
        action = np.clip(np.asarray(action, dtype=float).reshape(n, core.act_dim), -1.0, 1.0)
        start = np.zeros(n, dtype=bool)
        n_t = min(ecfg.agent_period, sim.n_ticks - sim.k)
        if ecfg.action_mode == "residual":
            u = residual_action(action[live], ecfg.residual_deadzone)
            res_sq[live] += n_t * np.mean((u * bound[live]) ** 2, axis=1)
        ticks += n_t
        batch = core.step(slots[live], action[live])
        obs = obs.copy()
        obs[live] = batch.obs
        done[live] = batch.terminated | batch.truncated
    # An episode that failed early (the env's joint-range bound, which evaluation cannot lift)
    # is finished with a neutral action (zero residual: the base controller; zero gains
    # change; zero torque in torque mode), so every episode is scored over its full length
    # like the classical controllers' runs.
    while not sim.done:
        if ecfg.action_mode == "torque":
            sim.tick(torque_override=np.zeros((n, 2)))
        else:
            if ecfg.action_mode == "gains":
                sim.controller.set_gain_scale({})
            sim.tick()
        ticks += 1
    result = sim.result()
    share = np.full(n, np.nan)
    if ecfg.action_mode == "residual":
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.sqrt(res_sq / ticks) / result.metrics["torque_rms"]
    return result, share


#: The classical controllers as policies, for ``--agent contour_env.learn.agents:CCCANTSMC_POLICY``.
PID_POLICY = ControllerPolicy("PID")
NTSMC_POLICY = ControllerPolicy("NTSMC")
ANTSMC_POLICY = ControllerPolicy("ANTSMC")
CCCANTSMC_POLICY = ControllerPolicy("CCCANTSMC")
