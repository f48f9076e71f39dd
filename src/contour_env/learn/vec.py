"""The training env: several suite scenarios as one SB3 VecEnv, and the engine of each.

:class:`ScenarioMixVecEnv` spreads the training scenarios round-robin over the envs (one batched
:class:`~contour_env.envs.sb3.ContourTrackingSB3VecEnv` per scenario); :func:`make_train_env`
seeds it and adds SB3's ``VecMonitor``. :func:`base_contour_rms` measures the base controller
on each scenario (``--reward-scale base``). rl-zoo builds ``n_envs`` copies of one gymnasium
env (``ExperimentManager.create_envs``), which cannot mix scenarios, hence this VecEnv.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from contour_env.envs.config import check_actions
from contour_env.envs.sb3 import ContourTrackingSB3VecEnv
from contour_env.envs.vector import check_seed
from contour_env.learn.errors import UsageError

__all__ = [
    "REWARD_SCALE_SEEDS",
    "ScenarioMixVecEnv",
    "base_contour_rms",
    "engines_for",
    "make_train_env",
]


def _scenario_name(scenario: Any) -> str:
    """The name of a suite scenario given by name or as a Scenario."""
    return scenario if isinstance(scenario, str) else scenario.name


def _fast_supported(env_kwargs: Mapping[str, Any], scenario: str) -> str | None:
    """None if the fast engine runs ``scenario`` with these env kwargs, else why not."""
    try:
        from contour_env.engine import compiled as fast
    except ImportError as exc:
        return f"contour_env.engine.compiled does not import ({exc})"
    from contour_env.envs.env import make_config

    cfg = make_config(scenario=scenario, **env_kwargs)
    check = getattr(fast, "unsupported_reason", None)
    if check is not None:
        return check(cfg.scenario, cfg.make_controller())
    return None if fast.supports(cfg.scenario, cfg.make_controller()) else "unsupported"


def engines_for(
    scenarios: Sequence[Any], env_kwargs: Mapping[str, Any], engine: str
) -> dict[str, str]:
    """The engine of each scenario (names or Scenario objects), keyed by name: ``fast`` where
    ``contour_env.engine.compiled`` supports it."""
    names = [_scenario_name(s) for s in scenarios]
    if engine == "numpy":  # "fast" and "auto": fast where supported
        return {n: "numpy" for n in names}
    return {
        n: "fast" if _fast_supported(env_kwargs, s) is None else "numpy"
        for n, s in zip(names, scenarios, strict=True)
    }


class ScenarioMixVecEnv(VecEnv):
    """Several scenarios as one SB3 ``VecEnv``: one batched env per scenario, concatenated.

    Env ``i`` runs ``scenarios[i % len(scenarios)]`` (a suite name or a Scenario), or the
    scenario named ``env_scenarios[i]`` when that is given (a weighted mix); the envs of one
    scenario share one :class:`~contour_env.envs.sb3.ContourTrackingSB3VecEnv` (one batched
    simulation). ``seed(s)`` gives env i the seed ``s + i``. ``infos``: the sub-envs' (default
    ``"episode"``: an env's info only at its episode's end, all that SB3 and VecMonitor read).
    ``fused`` (default True): step every scenario in one compiled call where the compiled
    engine runs it (:class:`contour_env.envs.mix_step.MixStep`; the same steps, bit for bit, as
    ``fused=False``, which steps the scenarios one at a time). ``fused_threads``: numba threads
    of that call (default 1; on 2 cores, 2 threads run the call about 1.8x as fast when nothing
    else runs, but their spinning thread pool slows PyTorch and any training beside it).
    """

    def __init__(
        self,
        scenarios: Sequence[Any],
        n_envs: int,
        env_kwargs: Mapping[str, Any],
        engines: Mapping[str, str],
        per_scenario: Mapping[str, Mapping[str, Any]] | None = None,
        infos: str = "episode",
        env_scenarios: Sequence[str] | None = None,
        fused: bool = True,
        fused_threads: int = 1,
    ):
        if n_envs < len(scenarios):
            raise UsageError(
                f"--n-envs {n_envs} is fewer than the {len(scenarios)} training scenarios "
                "(each env runs one scenario): raise --n-envs or pass fewer --scenarios"
            )
        self.scenarios = [_scenario_name(sc) for sc in scenarios]
        if env_scenarios is None:
            env_scenarios = [self.scenarios[i % len(scenarios)] for i in range(n_envs)]
        if len(env_scenarios) != n_envs or set(env_scenarios) != set(self.scenarios):
            raise UsageError(
                f"env_scenarios must name one of the {len(scenarios)} scenarios for each of the "
                f"{n_envs} envs, each scenario at least once; got {list(env_scenarios)!r}"
            )
        groups = [[i for i, n in enumerate(env_scenarios) if n == name] for name in self.scenarios]
        self.subs = [
            ContourTrackingSB3VecEnv(
                num_envs=len(g),
                scenario=sc,
                engine=engines[name],
                infos=infos,
                **{**env_kwargs, **dict((per_scenario or {}).get(name, {}))},
            )
            for sc, name, g in zip(scenarios, self.scenarios, groups, strict=True)
        ]
        self.groups = [np.asarray(g, dtype=np.int64) for g in groups]
        self.env_scenario = list(env_scenarios)
        self._owner = {i: (j, k) for j, g in enumerate(groups) for k, i in enumerate(g)}
        first = self.subs[0]
        super().__init__(n_envs, first.observation_space, first.action_space)
        self.metadata = first.metadata
        self._act_shape = (n_envs, *first.action_space.shape)
        self.mix_step = None  # the fused step (envs.mix_step), where the compiled engine runs
        if fused and any(e == "fast" for e in engines.values()):
            from contour_env.envs.mix_step import MixStep

            self.mix_step = MixStep(
                self.subs, self.groups, first.action_space.shape[0], threads=fused_threads
            )

    def seed(self, seed=None):
        seed = check_seed(seed)
        if seed is None:
            return [None] * self.num_envs
        for sub, g in zip(self.subs, self.groups, strict=True):
            sub._seeds = [int(seed) + int(i) for i in g]
        return [int(seed) + i for i in range(self.num_envs)]

    def reset(self):
        obs = np.zeros((self.num_envs, *self.observation_space.shape), np.float32)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        for sub, g in zip(self.subs, self.groups, strict=True):
            sub.set_options([self._options[i] for i in g])  # SB3's set_options, per env
            obs[g] = sub.reset()
            for j, i in enumerate(g):
                infos[i] = sub.reset_infos[j]
        self.reset_infos = infos
        self._reset_options()
        return obs

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        actions = getattr(self, "_actions", None)
        if actions is None:
            raise RuntimeError("step_async() must be called before step_wait()")
        self._actions = None
        obs = np.zeros((self.num_envs, *self.observation_space.shape), np.float32)
        rew = np.zeros(self.num_envs, np.float32)
        done = np.zeros(self.num_envs, bool)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        if self.mix_step is not None:  # one compiled call (envs.mix_step)
            a = check_actions(actions, self._act_shape)
            for i, info in self.mix_step.step(a, obs, rew, done).items():
                infos[i] = info
            return obs, rew, done, infos
        actions = np.asarray(actions)
        for sub, g in zip(self.subs, self.groups, strict=True):  # one scenario at a time
            sub.step_async(actions[g])
            o, r, d, inf = sub.step_wait()
            obs[g], rew[g], done[g] = o, r, d
            for j, i in enumerate(g):
                infos[i] = inf[j]
        return obs, rew, done, infos

    def close(self):
        for sub in self.subs:
            sub.close()

    def _owners(self, indices):
        for i in self._get_indices(indices):
            j, k = self._owner[int(i)]
            yield self.subs[j], k

    def get_attr(self, attr_name, indices=None):
        if attr_name == "scenario_name":
            return [self.env_scenario[i] for i in self._get_indices(indices)]
        return [sub.get_attr(attr_name, [k])[0] for sub, k in self._owners(indices)]

    def set_attr(self, attr_name, value, indices=None):
        if indices is not None and len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("set_attr: set an attribute for all envs (indices=None)")
        if hasattr(self, attr_name):  # the mix's own (subs, mix_step, num_envs, ...)
            raise ValueError(
                f"set_attr: {attr_name!r} is part of the training mix itself, not a setting; "
                "set_attr sets only attributes of your own on its envs"
            )
        for sub in self.subs:  # each refuses its configuration and simulator (envs.sb3)
            sub.set_attr(attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [
            sub.env_method(method_name, *method_args, indices=[k], **method_kwargs)[0]
            for sub, k in self._owners(indices)
        ]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]


def make_train_env(
    scenarios: Sequence[str],
    n_envs: int,
    env_kwargs: Mapping[str, Any],
    engines: Mapping[str, str],
    seed: int,
    monitor_file: str | None = None,
    per_scenario: Mapping[str, Mapping[str, Any]] | None = None,
    env_scenarios: Sequence[str] | None = None,
):
    """The training VecEnv: the scenarios round-robin over ``n_envs`` envs (or env i on
    ``env_scenarios[i]``), with VecMonitor.

    ``scenarios``: suite names or :class:`Scenario` objects (e.g. a suite scenario with a wider
    initial-state spread, ``--q0-spread``), keyed by name in ``engines`` and ``per_scenario``;
    ``per_scenario[name]`` overrides env kwargs for that scenario's envs (reward weights)."""
    venv = ScenarioMixVecEnv(
        scenarios, n_envs, env_kwargs, engines, per_scenario, env_scenarios=env_scenarios
    )
    venv.seed(seed)
    return VecMonitor(venv, filename=monitor_file)


#: Episode seeds of the base-controller runs that set ``--reward-scale base`` (apart from the
#: leaderboard's 0.., the validation's 10000..).
REWARD_SCALE_SEEDS = (20_000, 20_001, 20_002)


def base_contour_rms(
    scenarios: Sequence[Any], env_kwargs: Mapping[str, Any], engines: Mapping[str, str]
) -> dict[str, float]:
    """The base controller's mean contour RMS [m] per scenario (names or Scenario objects;
    seeds REWARD_SCALE_SEEDS), keyed by name."""
    from contour_env.engine import simulate
    from contour_env.envs.env import make_config

    kw = {k: v for k, v in env_kwargs.items() if k in ("controller", "controller_kwargs")}
    out = {}
    for sc in scenarios:
        n = _scenario_name(sc)
        cfg = make_config(scenario=sc, **kw)
        res = simulate(cfg.scenario, cfg.make_controller(), REWARD_SCALE_SEEDS, engine=engines[n])
        out[n] = float(np.mean(res.metrics["contour_rms"]))
    return out


def base_scaled_weights(weights: Mapping[str, float], rms_m: float) -> dict[str, float]:
    """``--reward-scale base``: the reward ``weights`` of a scenario whose base controller
    scores a contour RMS of ``rms_m`` [m], so that its reward comes in units of that RMS in mm:
    every weight over it, and the squared contour term's (``contour_sq``, in mm^2) over its
    square, so that ``S`` averages about 1 on every scenario as ``C`` does."""
    f = 1.0 / max(rms_m * 1e3, 1e-6)
    return {k: v * (f * f if k == "contour_sq" else f) for k, v in weights.items()}
