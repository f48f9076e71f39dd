"""The validation score during training: the leaderboard's relative contour RMS.

:class:`Validator` runs a model on the validation scenarios through
:func:`contour_env.learn.agents.run_agent` (as the leaderboard does, row by row) and scores it
against CCCANTSMC with the paper's gains on the same seeds and engine. (rl-zoo validates with
SB3's ``EvalCallback`` on copies of the training env, which scores episode reward, not the
leaderboard's score.)
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["Validator", "base_law"]


class _EvalPolicy:
    """A model as a run_agent policy: env kwargs of the agent, observations normalised."""

    def __init__(self, model, env_kwargs: Mapping[str, Any], vecnorm=None):
        from contour_env.learn.agents import rowwise

        self.model = model
        self.predictor = rowwise(model)  # as the leaderboard runs it
        self.env_kwargs = dict(env_kwargs)
        self.vecnorm = vecnorm
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.name = "training"

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = observation
        if self.vecnorm is not None:
            obs = self.vecnorm.normalize_obs(observation)
        return self.predictor.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )


def _run_agent(policy, scenario, seeds, engine: str):
    """run_agent on ``engine`` (its ``engine`` argument where it has one, else env_kwargs)."""
    from contour_env.learn.agents import run_agent

    if "engine" in inspect.signature(run_agent).parameters:
        return run_agent(policy, scenario, seeds, engine=engine)
    policy.env_kwargs = {**policy.env_kwargs, "engine": engine}
    return run_agent(policy, scenario, seeds)


def _ratio(agent, base) -> float:
    """The do-no-harm ratio of one scenario: the mean of ``agent``'s contour RMS over the
    mean of ``base``'s, on the same seeds (inf where it is not finite)."""
    r = float(np.mean(np.asarray(agent, dtype=float))) / float(np.mean(base))
    return r if math.isfinite(r) else math.inf


def base_law(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """The base controller of an env (its ``controller`` and ``controller_kwargs``), in the
    form :class:`Validator`'s ``base`` takes."""
    return {
        "controller": env_kwargs.get("controller", "CCCANTSMC"),
        "controller_kwargs": env_kwargs.get("controller_kwargs") or {},
    }


class Validator:
    """The validation score of a model: the leaderboard's relative contour RMS.

    ``score = exp(mean_s log(mean(agent_s) / mean(ref_s)))`` over the scenarios s, with the
    contour RMS of each episode seed, the reference CCCANTSMC (paper gains) run through
    :func:`contour_env.learn.agents.run_agent` with the same seeds and engine.

    ``base``: the agent's base controller (``{"controller": name, "controller_kwargs": {...}}``,
    as in the env kwargs) or None. With it, each evaluation also gives the do-no-harm figures
    of the leaderboard: ``harm`` = the largest ``mean(agent_s) / mean(base_s)`` over the
    scenarios (same seeds), and ``harm_scenario``, the scenario where it is; and the effort
    figure ``chattering``, the leaderboard's chattering scale against the base:
    ``exp(mean_s log(mean(chat_agent_s) / mean(chat_base_s)))``.

    ``scenarios`` and ``guard``: suite names or :class:`~contour_env.model.scenarios.Scenario`
    objects (generated ones, :func:`contour_env.learn.shapes.shape_scenarios`). ``guard``
    (needs ``base``): scenarios that only guard against harm. They are run on ``guard_seeds``
    (default ``seeds``) against the base alone, count in ``harm`` (and ``harm_scenario``) and
    nowhere else: the score and ``chattering`` stay the validation scenarios'. An evaluation
    with a guard also gives ``guard_harm``, ``guard_harm_scenario`` and
    ``guard_per_scenario`` (each guard scenario's ratio).
    """

    def __init__(
        self,
        scenarios: Sequence[str],
        seeds: Sequence[int],
        env_kwargs: Mapping[str, Any],
        engines: Mapping[str, str],
        reference: str = "CCCANTSMC",
        base: Mapping[str, Any] | None = None,
        guard: Sequence[Any] = (),
        guard_seeds: Sequence[int] | None = None,
    ):
        from contour_env.learn.agents import ControllerPolicy
        from contour_env.model.scenarios import get_scenario

        self.scenarios = {sc.name: sc for sc in map(get_scenario, scenarios)}
        self.guard = {sc.name: sc for sc in map(get_scenario, guard)}
        if self.guard and base is None:
            raise ValueError("a Validator's guard scenarios need its base controller (base=)")
        both = sorted(set(self.scenarios) & set(self.guard))
        if both:
            raise ValueError(f"guard scenarios {both} are validation scenarios too")
        self.seeds = [int(s) for s in seeds]
        self.guard_seeds = self.seeds if guard_seeds is None else [int(s) for s in guard_seeds]
        self.env_kwargs = dict(env_kwargs)
        self.engines = dict(engines)
        self.seconds = 0.0
        t0 = time.perf_counter()
        self.reference = {}
        for name, sc in self.scenarios.items():
            res, _ = _run_agent(ControllerPolicy(reference), sc, self.seeds, self.engines[name])
            self.reference[name] = np.asarray(res.metrics["contour_rms"], dtype=float)
        self.base: dict[str, np.ndarray] = {}
        self.base_chattering: dict[str, np.ndarray] = {}
        self.guard_base: dict[str, np.ndarray] = {}
        if base is not None:
            law = ControllerPolicy(base["controller"], **dict(base.get("controller_kwargs") or {}))
            for name, sc in self.scenarios.items():
                res, _ = _run_agent(law, sc, self.seeds, self.engines[name])
                self.base[name] = np.asarray(res.metrics["contour_rms"], dtype=float)
                self.base_chattering[name] = np.asarray(res.metrics["chattering"], dtype=float)
            for name, sc in self.guard.items():
                res, _ = _run_agent(law, sc, self.guard_seeds, self.engines[name])
                self.guard_base[name] = np.asarray(res.metrics["contour_rms"], dtype=float)
        self.seconds += time.perf_counter() - t0

    def evaluate(self, model, vecnorm=None) -> dict[str, Any]:
        t0 = time.perf_counter()
        per: dict[str, dict[str, list[float]]] = {}
        logs = []
        for name, sc in self.scenarios.items():
            pol = _EvalPolicy(model, self.env_kwargs, vecnorm)
            res, share = _run_agent(pol, sc, self.seeds, self.engines[name])
            rms = np.asarray(res.metrics["contour_rms"], dtype=float)
            per[name] = {
                "contour_rms": rms.tolist(),
                "contour_max": np.asarray(res.metrics["contour_max"], float).tolist(),
                "chattering": np.asarray(res.metrics["chattering"], float).tolist(),
                "reference_contour_rms": self.reference[name].tolist(),
            }
            with np.errstate(divide="ignore", invalid="ignore"):
                logs.append(math.log(float(np.mean(rms)) / float(np.mean(self.reference[name]))))
        score = float(math.exp(np.mean(logs))) if logs else float("nan")
        if not math.isfinite(score):
            score = float("inf")
        out = {
            "score": score,
            "contour_rms_mean": float(np.mean([np.mean(v["contour_rms"]) for v in per.values()])),
            "scenarios": per,
        }
        if self.base:
            out.update(self._harm(per))
        if self.guard:
            out.update(self._guard(model, vecnorm, out))
        dt = time.perf_counter() - t0
        self.seconds += dt
        out["eval_s"] = dt
        return out

    def _harm(self, per: dict[str, dict[str, list[float]]]) -> dict[str, Any]:
        """The do-no-harm figures of one evaluation (``per``: its per-scenario results)."""
        ratios = {}
        for name, v in per.items():
            base = self.base[name]
            v["base_contour_rms"] = base.tolist()
            ratios[name] = _ratio(v["contour_rms"], base)
        worst = max(ratios, key=ratios.get)
        logs = []
        for name, v in per.items():
            base = self.base_chattering[name]
            v["base_chattering"] = base.tolist()
            with np.errstate(divide="ignore", invalid="ignore"):
                logs.append(math.log(float(np.mean(v["chattering"])) / float(np.mean(base))))
        chat = float(math.exp(np.mean(logs)))
        return {
            "harm": ratios[worst],
            "harm_scenario": worst,
            "harm_per_scenario": ratios,
            "chattering": chat if math.isfinite(chat) else math.inf,
        }

    def _guard(self, model, vecnorm, out: dict[str, Any]) -> dict[str, Any]:
        """The guard's figures of one evaluation, and ``harm`` over validation and guard."""
        ratios = {}
        for name, sc in self.guard.items():
            pol = _EvalPolicy(model, self.env_kwargs, vecnorm)
            res, _ = _run_agent(pol, sc, self.guard_seeds, self.engines[name])
            ratios[name] = _ratio(res.metrics["contour_rms"], self.guard_base[name])
        worst = max(ratios, key=ratios.get)
        extra = {
            "guard_harm": ratios[worst],
            "guard_harm_scenario": worst,
            "guard_per_scenario": ratios,
        }
        if ratios[worst] > out["harm"]:
            extra.update(harm=ratios[worst], harm_scenario=worst)
        return extra
