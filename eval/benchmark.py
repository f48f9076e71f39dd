"""Simulation speed, measured against Gymnasium's Acrobot in the same run.

    python eval/benchmark.py [--out bench.json] [--quick]

Figures (each also as a ratio to Acrobot-v1's steps per second in this run, measured again
around each group of figures: see "The anchor" below):

* Acrobot-v1: ``env.step`` calls per second (``gym.make``, random actions, reset on done;
  the actions are drawn from the action space before the timed loop, here and for every env
  below: ``Box.sample`` alone costs ~20 us, ``Discrete.sample`` ~1 us);
* one episode of the ``paper`` scenario with CCCANTSMC: control ticks per second (true-plant
  RK4 step + controller + metrics), numpy path (``sim.BatchSim``) and fast path
  (``fast.FastBatchSim``: one compiled call per episode, and one ``tick()`` call per tick);
* ``ContourTracking-v0``'s ``env.step`` per second at its default agent period, on its
  default engine (``"auto"``: the compiled one where supported) and on ``engine="numpy"``, if
  ``contour_env.envs.env`` imports (skipped with a note otherwise);
* batches of N = 64, 1024, 4096 episodes: episode-ticks per second summed over the batch, numpy
  path and fast path: the scalar kernel (one episode at a time) and the SIMD lane kernel
  (``contour_env.engine.lanes``, the default), each serial and across the cores
  (``numba.prange``);
* the same batches on a v2 scenario (``--v2-scenario``, default ``tri_loe_v2``: the whole drive
  chain, i.e. torque limit, drive lag, 1-2 ticks of delay, a 17-19 bit encoder and its filtered
  finite-difference velocity, with a loss-of-effectiveness fault), numpy path and the two
  kernels across the cores, beside ``paper``;
* the lane kernel alone in env steps per second (``FastBatchSim.advance_sums`` of one agent
  step, no env around it), on N = ``--vec-n`` episodes over the v2 train split's scenarios (one
  simulator each, as the training env runs them) and on the v2 scenario: the ceiling of the
  envs below;
* the batched envs in env steps per second (random actions, autoreset): the SB3 VecEnv of the
  training, :class:`contour_env.learn.vec.ScenarioMixVecEnv`, at N = ``--vec-n`` (default 64)
  over the v2 train split's scenarios (infos at episode ends only, as training uses it), with
  its fused step (:mod:`contour_env.envs.mix_step`, the default: one thread; and on 2 threads)
  and stepping the scenarios one at a time (``fused=False``, the path before it), and
  for each fused variant the env steps per second of the time spent inside its compiled call
  alone, in the same timed runs (the ceiling of that design: the Python around the call, the
  episode ends and their resets cost nothing there); the fused mix again after
  ``--vec-settle`` steps (default 30,000) of random actions, with its cohorts counted (an
  episode that ends early starts a cohort of its own for good, and small cohorts cost more
  per env: docs/speed.md); and
  one :class:`~contour_env.envs.sb3.ContourTrackingSB3VecEnv` and one
  :class:`~contour_env.envs.vector.ContourTrackingVectorEnv` of N envs on the v2 scenario.

A shipped agent's policy (``agents/v2/ppo_history_sq2g_v2``) evaluated one observation at a
time as the leaderboard runs it (``RowwisePredictor`` on batches of 50 rows, one torch thread):
rows per second on its BLAS path (the default), on the torch calls (``blas=False``) and through
SB3's per-row ``_predict`` (``direct=False``).

With ``--block-sweep [B ...]``: the lane kernel's marginal cost of one tick for one block of B
episodes of the v2 scenario, in episode-ticks per second (small blocks are far slower per
episode: the training mix runs blocks of 8), and its whole call of 5 ticks (an agent step) in
env steps per second, fixed costs included; B at most ``lanes.BLOCK``; refused, in one line,
with ``--v2-scenario none``.

Targets (issue 17): ``env.step`` at least 1x Acrobot's, the SB3 VecEnv over the train mix at
N = 64 at least 30x (issue 5's: one compiled episode 10x, a batch of 1024 200x, in ticks).

The anchor: a shared machine's speed drifts within a run (one run here measured Acrobot-v1 at
32,000 steps/s at its start and 17,000 a few minutes later, which made ``env.step`` read 0.8x
instead of 1.4x). So Acrobot-v1 is timed before the first group of figures and after each
group, and each figure's ratio is to the mean of the two rates around its group (``acrobot``
in each JSON row; ``acrobot_rates``: every one, in order).

Rates are the best of ``--repeat`` timed runs (the first, compiling, call is timed apart and
reported). The numpy path runs at most ``--numpy-ticks`` ticks per batch (its cost per tick is
flat, and a full 4096-episode run takes minutes); the fast path runs whole episodes.
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

# Targets of the project's issue 5, as multiples of Acrobot's steps per second.
TARGET_SINGLE = 10.0
TARGET_BATCH_1024 = 200.0
# Issue 17's, in env steps per second: one env.step, the SB3 VecEnv over the v2 train mix.
TARGET_ENV_STEP = 1.0
TARGET_SB3_MIX = 30.0
_N_ACTIONS = 1000  # random actions drawn before a timed loop, used in turn
#: The counts of a run, (default, with --quick); one given on the command line is kept.
_COUNTS = {
    "repeat": (3, 1),
    "acrobot_steps": (20000, 3000),
    "env_steps": (1000, 500),
    "numpy_ticks": (300, 50),
    "vec_steps": (300, 100),
    "vec_settle": (30000, 200),
    "policy_calls": (40, 5),
}


def _best(fn, repeat: int, clock=None) -> float:
    """The shortest of ``repeat`` timed runs of ``fn`` [s]; with ``clock`` (a
    :class:`_CallClock`) installed around each run, ``clock.best``: its seconds in that run."""
    best = np.inf
    for _ in range(repeat):
        with clock if clock is not None else contextlib.nullcontext():
            t0 = time.perf_counter()
            fn()
            dt = time.perf_counter() - t0
        if dt < best:
            best = dt
            if clock is not None:
                clock.best = clock.seconds
    return best


def _path_name(lanes: bool, parallel: bool) -> str:
    kernel = "lanes" if lanes else "scalar"
    threads = "prange" if parallel else "serial"
    return f"fast {kernel} {threads}" + (" (default)" if lanes and parallel else "")


def bench_acrobot(steps: int, repeat: int) -> float:
    import gymnasium as gym

    env = gym.make("Acrobot-v1")
    env.reset(seed=0)
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(_N_ACTIONS)]

    def go():
        for i in range(steps):
            _, _, term, trunc, _ = env.step(acts[i % _N_ACTIONS])
            if term or trunc:
                env.reset()

    go()  # warm up
    return steps / _best(go, repeat)


class _Anchor:
    """Acrobot-v1 timed between the groups of figures (see "The anchor" in the module doc):
    :meth:`group` times it after a group and gives each of the group's rows the mean of the
    rates before and after it."""

    def __init__(self, steps: int, repeat: int):
        self.steps, self.repeat = steps, repeat
        self.rates = [bench_acrobot(steps, repeat)]

    def group(self, rows: list[dict]) -> list[dict]:
        self.rates.append(bench_acrobot(self.steps, self.repeat))
        for r in rows:
            r["acrobot"] = (self.rates[-2] + self.rates[-1]) / 2
        return rows


def _sim_parts(scenario: str = "paper", controller: str = "CCCANTSMC"):
    from contour_env.control.laws import make_controller
    from contour_env.model.plant import TwoLinkArm
    from contour_env.model.scenarios import get_scenario

    sc = get_scenario(scenario)
    return sc, (lambda: make_controller(controller, TwoLinkArm(sc.params), sc.dt))


def bench_batches(sc, make, batches, paths, args, first_batch) -> list[dict]:
    """Episode-ticks per second of ``sc`` for each batch size: numpy (its first
    ``--numpy-ticks`` ticks) and each fast path (lanes, parallel) in ``paths`` (whole episodes).
    ``first_batch`` collects the first (compiling or cache-loading) call of each path."""
    from contour_env.engine import compiled as fast
    from contour_env.engine.numpy_sim import BatchSim

    k = sc.n_ticks
    rows: list[dict] = []
    for n in batches:
        seeds = list(range(n))
        kn = min(k, args.numpy_ticks)
        sim_np = BatchSim(sc, make())

        def numpy_run(sim=sim_np, seeds=seeds, kn=kn):
            sim.reset(seeds)
            for _ in range(kn):
                sim.tick()

        rate = n * kn / _best(numpy_run, max(1, args.repeat - 1))
        rows.append(
            dict(
                figure="batch",
                scenario=sc.name,
                path="numpy",
                n=n,
                rate=rate,
                unit="episode-ticks/s",
                ticks=kn,
            )
        )
        for lanes, parallel in paths:
            sim = fast.FastBatchSim(sc, make(), parallel=parallel, lanes=lanes)
            if (sc.name, lanes, parallel) not in first_batch:
                t0 = time.perf_counter()
                sim.run(seeds[:8])
                first_batch[sc.name, lanes, parallel] = time.perf_counter() - t0

            def fast_run(sim=sim, seeds=seeds):
                sim.reset(seeds)
                sim.advance(k)

            rate = n * k / _best(fast_run, args.repeat)
            rows.append(
                dict(
                    figure="batch",
                    scenario=sc.name,
                    path=_path_name(lanes, parallel),
                    n=n,
                    rate=rate,
                    unit="episode-ticks/s",
                    ticks=k,
                )
            )
            # The kernel alone (reset, i.e. the specs' sampling, excluded).
            sim.reset(seeds)
            t0 = time.perf_counter()
            sim.advance(k)
            rows[-1]["kernel_rate"] = n * k / (time.perf_counter() - t0)
    return rows


def bench_env(steps: int, repeat: int, **env_kwargs) -> tuple[float | None, str]:
    try:
        import gymnasium as gym

        import contour_env.envs.env  # noqa: F401  (registers ContourTracking-v0)

        env = gym.make("ContourTracking-v0", **env_kwargs)
    except Exception as exc:  # the env is optional here: report why it was skipped
        return None, f"skipped: {type(exc).__name__}: {exc}"
    env.reset(seed=0)
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(_N_ACTIONS)]

    def go():
        for i in range(steps):
            _, _, term, trunc, _ = env.step(acts[i % _N_ACTIONS])
            if term or trunc:
                env.reset()

    go()
    rate = steps / _best(go, repeat)
    period = getattr(env.unwrapped, "agent_period", None)
    note = f"agent period {period} ticks" if period is not None else "default agent period"
    engine = getattr(getattr(env.unwrapped, "config", None), "engine", None)
    how = "engine=" + env_kwargs["engine"] if "engine" in env_kwargs else "default engine"
    return rate, f"{how}: {engine}, {note}"


def _vec_rate(
    venv, n: int, steps: int, repeat: int, sb3: bool, clock=None, settle: int = 0
) -> float:
    """Env steps per second of a vector env of ``n`` envs under random actions in [-1, 1]
    (``clock``: as :func:`_best`'s, around each timed run), timed from its reset, or with
    ``settle`` (an SB3 VecEnv) after that many steps of them."""
    rng = np.random.default_rng(0)
    shape = (n, *(venv.action_space.shape[1:] if not sb3 else venv.action_space.shape))
    acts = [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(16)]
    if sb3:
        venv.seed(0)
        venv.reset()
        for i in range(settle):  # untimed: the episodes run on, as in a long training run
            venv.step_async(acts[i % 16])
            venv.step_wait()
    else:
        venv.reset(seed=0)

    def go():
        for i in range(steps):
            if sb3:
                venv.step_async(acts[i % 16])
                venv.step_wait()
            else:
                venv.step(acts[i % 16])

    go()  # warm up (compiles or loads the kernels)
    return n * steps / _best(go, repeat, clock)


class _CallClock:
    """Time spent inside the fused step's compiled call (``envs.mix_step._mix_run`` and its
    threaded twin) while it is installed (counted from 0 at each ``with``): the share of a mix
    step that runs compiled code."""

    def __init__(self):
        self.seconds = 0.0
        self.best = np.inf  # the seconds of _best's shortest run

    def __enter__(self):
        from contour_env.envs import mix_step

        self.seconds = 0.0
        self._mod = mix_step
        self._saved = {name: getattr(mix_step, name) for name in ("_mix_run", "_mix_run_threads")}
        for name, fn in self._saved.items():
            setattr(mix_step, name, self._timed(fn))
        return self

    def _timed(self, fn):
        def call(*args):
            t0 = time.perf_counter()
            fn(*args)
            self.seconds += time.perf_counter() - t0

        return call

    def __exit__(self, *exc):
        for name, fn in self._saved.items():
            setattr(self._mod, name, fn)


def _kernel_rate(names: list[str], n: int, steps: int, repeat: int, period: int = 5) -> float:
    """Env steps per second of the lane kernel alone: ``FastBatchSim.advance_sums`` of
    ``period`` ticks (one agent step, the base controller, the reward's sums), on ``n``
    episodes spread round-robin over the scenarios ``names``, one simulator each, as the
    training env spreads them; no observation, reward, info or Python env around it."""
    from contour_env.engine.compiled import FastBatchSim

    sims = []
    for j, name in enumerate(names):
        sc, make = _sim_parts(name)
        k = len(range(j, n, len(names)))
        sim = FastBatchSim(sc, make())
        sim.reset(list(range(k)))
        sims.append((sim, k, np.zeros((k, 2)), np.zeros((k, 4))))

    def go():
        for _ in range(steps):
            for sim, k, r, sums in sims:
                if sim.done:
                    sim.reset(list(range(k)))
                sim.advance_sums(period, 0, r, sums)

    go()  # warm up (compiles or loads the kernel)
    return n * steps / _best(go, repeat)


def bench_blocks(sc, make, sizes: list[int], repeat: int) -> list[dict]:
    """The lane kernel's marginal cost of one tick for one block of B episodes (B in
    ``sizes``), as episode-ticks per second: calls of 45 ticks against calls of 5
    (``FastBatchSim.advance_sums``, one agent step's kind of call), so the per-call cost
    cancels. Small blocks pay a fixed cost per tick (the stage loops, the tick's scalar
    work) over few lanes: the training mix runs blocks of 8 (8 scenarios over 64 envs).
    Beside it, the whole call of 5 ticks, in env steps per second (B / its time): the
    marginal tick hides a call's fixed cost, which that includes, with Python's dispatch of
    the kernel's arguments (which the fused mix step does not pay)."""
    from contour_env.engine.compiled import FastBatchSim

    def per_call(sim, b, period):
        r, sums = np.zeros((b, 2)), np.zeros((b, 4))
        best = np.inf
        for _ in range(repeat + 1):  # the first run warms up
            sim.reset(list(range(b)))
            t0, calls = time.perf_counter(), 0
            while sim.k + period < sim.n_ticks and calls < 100:
                sim.advance_sums(period, 0, r, sums)
                calls += 1
            best = min(best, (time.perf_counter() - t0) / calls)
        return best

    rows = []
    for b in sizes:
        sim = FastBatchSim(sc, make(), parallel=False)
        call5 = per_call(sim, b, 5)
        tick = max((per_call(sim, b, 45) - call5) / 40, 1e-12)
        rows += [
            dict(figure="lane kernel, one block, marginal tick", path="FastBatchSim.advance_sums",
                 n=b, rate=b / tick, unit="episode-ticks/s", scenario=sc.name),
            dict(figure="lane kernel, one block, a call of 5 ticks",
                 path="FastBatchSim.advance_sums", n=b, rate=b / call5, unit="env steps/s",
                 scenario=sc.name),
        ]  # fmt: skip
    return rows


#: The block sizes ``--block-sweep`` times by default (those up to ``lanes.BLOCK``).
SWEEP = (1, 4, 8, 16, 32, 64, 128, 256)

#: The shipped agent whose policy rows are timed (the leaderboard's best on v2).
POLICY_AGENT = Path(__file__).resolve().parents[1] / "agents" / "v2" / "ppo_history_sq2g_v2"
POLICY_BATCH = 50  # rows per predict call: the leaderboard's 50 seeds of a scenario


def bench_policy(args) -> tuple[list[dict], list[str]]:
    """A shipped agent's policy evaluated one observation at a time, as the leaderboard runs
    it (``RowwisePredictor``, ``predict`` on batches of 50 rows, one torch thread): rows per
    second on the BLAS path, on the torch calls (``blas=False``) and through SB3's own
    per-row ``_predict`` (``direct=False``)."""
    try:
        import torch

        from contour_env.learn.safe_agent import RowwisePredictor, load_safe_agent
    except ImportError as exc:  # torch and SB3 are optional here: say why the rows are missing
        return [], [f"policy rows skipped: {type(exc).__name__}: {exc}"]
    if not POLICY_AGENT.is_dir():
        return [], [f"policy rows skipped: no agent folder at {POLICY_AGENT}"]
    agent = load_safe_agent(POLICY_AGENT)
    dim = agent.observation_space.shape[0]
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(args.policy_calls, POLICY_BATCH, dim)).astype(np.float32)
    variants = [
        ("RowwisePredictor (default: BLAS path)", {}),
        ("RowwisePredictor(blas=False)", {"blas": False}),
        ("RowwisePredictor(direct=False)", {"direct": False}),
    ]
    rows, notes = [], []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for path, kw in variants:
            pred = RowwisePredictor(agent.policy, **kw)
            pred.predict(obs[0])  # the first call compiles or loads, and checks the BLAS path

            def go(pred=pred):
                for batch in obs:
                    pred.predict(batch)

            rows.append(
                dict(figure=f"agent policy, row by row, batches of {POLICY_BATCH}", path=path,
                     n=POLICY_BATCH, rate=obs.shape[0] * POLICY_BATCH / _best(go, args.repeat),
                     unit="rows/s", scenario=POLICY_AGENT.name)
            )  # fmt: skip
            if not kw and pred._blas_ok is not True:
                notes.append("the BLAS path is off here: its row is the torch calls' path")
    finally:
        torch.set_num_threads(threads)
    return rows, notes


def bench_vec(args, group=lambda rows: rows) -> tuple[list[dict], list[str]]:
    """The batched envs' env steps per second (see the module docstring); ``group``
    (:meth:`_Anchor.group`) takes each figure's rows as they are measured."""
    rows: list[dict] = []
    notes: list[str] = []
    n, steps = args.vec_n, args.vec_steps
    try:
        from contour_env.envs.sb3 import ContourTrackingSB3VecEnv
        from contour_env.envs.vector import ContourTrackingVectorEnv
        from contour_env.learn.vec import ScenarioMixVecEnv, engines_for
        from contour_env.model.scenarios import scenarios_in_split
    except ImportError as exc:  # SB3 is optional here: say why the rows are missing
        return rows, [f"vector envs skipped: {type(exc).__name__}: {exc}"]
    train = scenarios_in_split("train")
    rows += group([
        dict(figure=f"lane kernel alone, v2 train mix ({len(train)} simulators)",
             path="FastBatchSim.advance_sums", n=n,
             rate=_kernel_rate(train, n, steps, args.repeat), unit="env steps/s",
             scenario="train split")
    ])  # fmt: skip
    engines = engines_for(train, {}, "auto")
    # The training env as it runs (the fused step, one thread), on 2 threads, and its scenarios
    # one by one as before the fused step (envs.mix_step; code before it has no such options).
    # Last, the default mix again after --vec-settle steps: an episode that ends before the
    # others of its scenario (an early termination, rare) starts a cohort of its own for good,
    # and a small cohort costs more per env (docs/speed.md, "A long run's cohorts").
    variants = [(f"SB3 VecEnv, v2 train mix ({len(train)} scenarios)", "ScenarioMixVecEnv", {}, 0)]
    if "fused_threads" in inspect.signature(ScenarioMixVecEnv).parameters:
        variants += [
            ("SB3 VecEnv, v2 train mix, fused step on 2 threads",
             "ScenarioMixVecEnv(fused_threads=2)", {"fused_threads": 2}, 0),
            ("SB3 VecEnv, v2 train mix, one scenario at a time",
             "ScenarioMixVecEnv(fused=False)", {"fused": False}, 0),
            (f"SB3 VecEnv, v2 train mix, after {args.vec_settle:,} steps",
             "ScenarioMixVecEnv, settled", {}, args.vec_settle),
        ]  # fmt: skip
    for figure, path, kw, settle in variants:
        mix = ScenarioMixVecEnv(train, n, {}, engines, **kw)
        fused = getattr(mix, "mix_step", None)
        if settle and not hasattr(fused, "cohorts"):  # code before the cohorts were counted
            continue
        clock = None if fused is None else _CallClock()
        rate = _vec_rate(mix, n, steps, args.repeat, sb3=True, clock=clock, settle=settle)
        extra = {}
        if settle:
            extra["cohorts"] = fused.cohorts
            figure = f"{figure} ({fused.cohorts} cohorts)"
        mine = [
            dict(figure=figure, path=path, n=n, rate=rate, unit="env steps/s",
                 scenario="train split", **extra)
        ]  # fmt: skip
        if clock is not None:  # the same steps' compiled call alone: the design's ceiling
            mine.append(
                dict(figure=f"{figure}: its compiled call alone", path=f"{path} compiled call",
                     n=n, rate=n * steps / clock.best, unit="env steps/s",
                     scenario="train split", **extra)
            )  # fmt: skip
        rows += group(mine)
    if args.v2 is not None:
        name = args.v2[0].name
        rows += group([
            dict(figure="lane kernel alone, one simulator", path="FastBatchSim.advance_sums",
                 n=n, rate=_kernel_rate([name], n, steps, args.repeat), unit="env steps/s",
                 scenario=name)
        ])  # fmt: skip
        for infos in ("step", "episode"):
            try:
                venv = ContourTrackingSB3VecEnv(n, scenario=name, infos=infos)
            except (TypeError, ValueError):  # before the infos option: every step's infos
                if infos == "episode":
                    continue
                venv = ContourTrackingSB3VecEnv(n, scenario=name)
            rows += group([
                dict(figure=f"SB3 VecEnv (infos={infos})", path="ContourTrackingSB3VecEnv", n=n,
                     rate=_vec_rate(venv, n, steps, args.repeat, sb3=True), unit="env steps/s",
                     scenario=name)
            ])  # fmt: skip
        venv = ContourTrackingVectorEnv(n, scenario=name)
        rows += group([
            dict(figure="gymnasium vector env", path="ContourTrackingVectorEnv", n=n,
                 rate=_vec_rate(venv, n, steps, args.repeat, sb3=False), unit="env steps/s",
                 scenario=name)
        ])  # fmt: skip
    return rows, notes


def _parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", help="write the figures as JSON to this path")
    ap.add_argument("--force", action="store_true", help="replace an existing --out file")
    ap.add_argument(
        "--repeat", type=int, help="timed runs per figure, best kept (default 3; --quick: 1)"
    )
    ap.add_argument("--acrobot-steps", type=int, help="default 20000 (--quick: 3000)")
    ap.add_argument("--env-steps", type=int, help="default 1000 (--quick: 500)")
    ap.add_argument(
        "--numpy-ticks", type=int, help="ticks per numpy batch run (default 300; --quick: 50)"
    )
    ap.add_argument("--batch", type=int, nargs="+", help="batch sizes (default 64 1024 4096)")
    ap.add_argument(
        "--v2-scenario",
        default="tri_loe_v2",
        help="the v2 scenario whose batches (and one-scenario VecEnv and vector env) are timed "
        "beside paper's ('none': skip them)",
    )
    ap.add_argument("--vec-n", type=int, default=64, help="envs of the vector-env figures")
    ap.add_argument(
        "--vec-steps", type=int, help="vector steps per timed run (default 300; --quick: 100)"
    )
    ap.add_argument(
        "--vec-settle",
        type=int,
        help="random-action steps of the training mix before its settled figure is timed "
        "(default 30000; --quick: 200)",
    )
    ap.add_argument(
        "--policy-calls",
        type=int,
        help=f"predict calls of {POLICY_BATCH} rows per timed run of the policy rows "
        "(default 40; --quick: 5)",
    )
    ap.add_argument(
        "--block-sweep",
        type=int,
        nargs="*",
        metavar="B",
        help="also time the lane kernel's tick, and its call of 5 ticks, for one block of B "
        "episodes on the v2 scenario (no B: " + " ".join(map(str, SWEEP[:3])) + ", then "
        "doubling up to the kernel's block; not with --v2-scenario none); off by default",
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="fewer repeats and steps (a smoke test; the counts given explicitly still hold)",
    )
    args = ap.parse_args(argv)
    if args.out:  # before the minutes of timing, not after them
        from contour_env.learn.atomic import file_problem

        problem = file_problem(args.out)
        if problem is not None:
            ap.error(f"--out {args.out}: {problem}")
        if Path(args.out).exists() and not args.force:
            ap.error(f"--out {args.out} exists (an earlier run's figures); --force replaces it")
    for name, (full, quick) in _COUNTS.items():
        value = getattr(args, name)
        if value is None:
            setattr(args, name, quick if args.quick else full)
        elif value < 1:
            ap.error(f"--{name.replace('_', '-')} must be an integer >= 1, got {value}")
    if args.quick:
        args.batch = args.batch or [64, 1024]
    args.batch = args.batch or [64, 1024, 4096]
    bad = [n for n in args.batch if n < 1]
    if bad:
        ap.error(f"--batch sizes must be >= 1, got {bad[0]}")
    if args.block_sweep is not None:
        from contour_env.engine.lanes import BLOCK  # the most episodes one block holds

        args.block_sweep = args.block_sweep or [b for b in SWEEP if b <= BLOCK]
        bad = [b for b in args.block_sweep if not 1 <= b <= BLOCK]
        if bad:
            ap.error(f"--block-sweep sizes must be within [1, {BLOCK}] (one block), got {bad[0]}")
    if args.block_sweep is not None and args.v2_scenario.lower() == "none":
        ap.error(
            "--block-sweep times the --v2-scenario's blocks, and --v2-scenario is none; "
            "give a v2 scenario (default tri_loe_v2) or drop --block-sweep"
        )
    if args.vec_n < 8:
        ap.error(f"--vec-n must be >= 8 (one env per train scenario), got {args.vec_n}")
    args.v2 = None
    if args.v2_scenario.lower() != "none":
        from contour_env.engine.compiled import unsupported_reason
        from contour_env.model.scenarios import get_suite

        if args.v2_scenario not in get_suite(2).scenarios or args.v2_scenario == "paper":
            ap.error(
                f"--v2-scenario {args.v2_scenario!r}: expected a scenario of suite v2 other than "
                "paper (timed already), e.g. tri_loe_v2, or none"
            )
        try:
            args.v2 = _sim_parts(args.v2_scenario)
        except ValueError as exc:
            ap.error(f"--v2-scenario: {exc}")
        reason = unsupported_reason(args.v2[0], args.v2[1]())
        if reason is not None:
            ap.error(f"--v2-scenario {args.v2_scenario}: the fast path does not support {reason}")
    return args


def bench_single(sc, make, args) -> tuple[list[dict], float]:
    """One episode: numpy, fast in one call, fast with one tick() per tick; and the first
    (compiling or cache-loading) fast call's time."""
    from contour_env.engine.compiled import FastBatchSim
    from contour_env.engine.numpy_sim import BatchSim

    k = sc.n_ticks
    sim_np = BatchSim(sc, make())
    rows = [dict(figure="one episode", path="numpy", n=1, unit="ticks/s")]
    rows[-1]["rate"] = k / _best(lambda: sim_np.run([0]), max(1, args.repeat - 1))
    sim_f = FastBatchSim(sc, make(), parallel=False)
    t0 = time.perf_counter()
    sim_f.run([0])
    first = time.perf_counter() - t0
    rows.append(dict(figure="one episode", path="fast", n=1, unit="ticks/s"))
    rows[-1]["rate"] = k / _best(lambda: sim_f.run([0]), args.repeat)

    def by_tick():
        sim_f.reset([0])
        while not sim_f.done:
            sim_f.tick()

    rows.append(dict(figure="one episode, tick() per tick", path="fast", n=1, unit="ticks/s"))
    rows[-1]["rate"] = k / _best(by_tick, args.repeat)
    return rows, first


def _targets(rows: list[dict], scenario: str) -> dict:
    single = next(r for r in rows if r["figure"] == "one episode" and r["path"] == "fast")
    targets = {"single_episode_x_acrobot": (TARGET_SINGLE, single["x_acrobot"])}
    env = [r for r in rows if r["path"] == "env"]
    if env:
        targets["env_step_x_acrobot"] = (TARGET_ENV_STEP, env[0]["x_acrobot"])
    mix = [r for r in rows if r["path"] == "ScenarioMixVecEnv" and r["n"] == 64]
    if mix:
        targets["sb3_train_mix_64_x_acrobot"] = (TARGET_SB3_MIX, mix[0]["x_acrobot"])
    b1024 = [
        r["x_acrobot"]
        for r in rows
        if r["figure"] == "batch"
        and r["n"] == 1024
        and "fast" in r["path"]
        and r.get("scenario") == scenario
    ]
    if b1024:
        targets["batch_1024_x_acrobot"] = (TARGET_BATCH_1024, max(b1024))
    return {k: {"target": t, "got": g, "met": g >= t} for k, (t, g) in targets.items()}


def _print(rows, targets, first_calls, t_import, notes) -> None:
    import numba
    from rich.console import Console
    from rich.table import Table

    table = Table(title="simulation speed (CCCANTSMC), ratio to Acrobot-v1")
    for col in ("figure", "scenario", "path", "N", "rate", "unit", "Acrobot", "x Acrobot"):
        left = col in ("figure", "scenario", "path", "unit")
        table.add_column(col, justify="left" if left else "right")
    for r in rows:
        table.add_row(
            r["figure"], r.get("scenario", ""), r["path"], str(r["n"]), f"{r['rate']:,.0f}",
            r["unit"], f"{r['acrobot']:,.0f}", f"{r['x_acrobot']:.1f}",
        )  # fmt: skip
    console = Console(width=120)
    console.print(table)
    for name, t in targets.items():
        console.print(
            f"{name}: {t['got']:.1f} (target {t['target']:g}): {'met' if t['met'] else 'NOT met'}"
        )
    console.print(
        f"numba {numba.__version__}, {numba.get_num_threads()} threads; import "
        f"contour_env.engine.compiled {t_import:.2f} s; first compiled call (compile on a cold "
        "cache, a cache load otherwise): "
        + ", ".join(f"{name} {t:.2f} s" for name, t in first_calls.items())
    )
    for note in notes:
        console.print(note)


def _write_json(path: Path, out: dict) -> None:
    """Atomically (the package's writer)."""
    from contour_env.learn.atomic import write_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(out, indent=2))


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    import numba

    t_import = time.perf_counter()
    from contour_env.engine import compiled  # noqa: F401  (its import time is a figure)

    t_import = time.perf_counter() - t_import
    sc, make = _sim_parts()
    notes: list[str] = []
    anchor = _Anchor(args.acrobot_steps, args.repeat)
    acro = anchor.rates[0]
    rows = [
        dict(figure="Acrobot-v1 env.step", path="gymnasium", n=1, rate=acro, unit="steps/s",
             acrobot=acro)
    ]  # fmt: skip
    single, first_serial = bench_single(sc, make, args)
    for r in single:
        r["scenario"] = sc.name
    rows += anchor.group(single)
    for path, kwargs in (("env", {}), ("env numpy", {"engine": "numpy"})):
        rate, note = bench_env(args.env_steps, args.repeat, **kwargs)
        if rate is None:
            notes.append(f"ContourTracking-v0 env.step: {note}")
        else:
            rows += anchor.group([
                dict(figure=f"ContourTracking-v0 env.step ({note})", path=path, n=1, rate=rate,
                     unit="steps/s")
            ])  # fmt: skip
    vec_rows, vec_notes = bench_vec(args, anchor.group)
    rows += vec_rows
    notes += vec_notes
    policy_rows, policy_notes = bench_policy(args)
    rows += anchor.group(policy_rows)
    notes += policy_notes
    first_batch: dict[tuple[str, bool, bool], float] = {}
    all_paths = ((False, False), (False, True), (True, False), (True, True))
    rows += anchor.group(bench_batches(sc, make, args.batch, all_paths, args, first_batch))
    if args.v2 is not None:
        paths = ((False, True), (True, True))
        rows += anchor.group(bench_batches(*args.v2, args.batch, paths, args, first_batch))
    if args.block_sweep is not None:  # _parse refuses it with --v2-scenario none
        rows += anchor.group(bench_blocks(*args.v2, args.block_sweep, args.repeat))
    for r in rows:
        r["x_acrobot"] = r["rate"] / r["acrobot"]
    rates = anchor.rates
    notes.append(
        f"Acrobot-v1 timed {len(rates)} times, before and between the groups of figures: "
        f"{min(rates):,.0f}-{max(rates):,.0f} steps/s; each ratio is to the mean of the two "
        "around its group"
    )
    targets = _targets(rows, sc.name)
    first_calls = {"one_episode": first_serial} | {
        f"{name}_{'lanes' if la else 'scalar'}_{'prange' if pa else 'serial'}": t
        for (name, la, pa), t in first_batch.items()
    }
    _print(rows, targets, first_calls, t_import, notes)
    settings = {k: v for k, v in vars(args).items() if k != "v2"}
    out = {
        "rows": rows,
        "acrobot_steps_per_s": acro,
        "acrobot_rates": rates,
        "targets": targets,
        "notes": notes,
        "first_call_s": first_calls,
        "import_fast_s": t_import,
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "numba": numba.__version__,
            "numba_threads": numba.get_num_threads(),
            "numpy": np.__version__,
        },
        "settings": settings,
    }
    if args.out:
        _write_json(Path(args.out), out)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
