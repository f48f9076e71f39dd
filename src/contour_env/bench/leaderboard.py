"""The evaluation leaderboard: every method, one scenario suite, honest statistics, pictures.

``python eval/leaderboard.py`` (or ``python -m contour_env.bench.leaderboard``) scores the classical
controllers with the paper's gains, ``CCCANTSMC-tuned`` when its configuration is shipped, and
every shipped agent, on the whole suite with 10 seeds per scenario, and writes
``leaderboard.md``, ``leaderboard.csv``, ``leaderboard.json`` and PNG plots to the output
folder.

Statistics: per scenario and method, each score is the mean over seeds with a 95 % percentile
bootstrap confidence interval (resampling seeds, 2000 resamples, fixed generator). Aggregates
(per split and over the whole selection) are the mean over scenarios of the per-scenario
means; their interval resamples the seeds of every scenario jointly. Because one scenario can
have errors an order of magnitude above the rest (a stuck drive), the headline aggregate is
relative: the geometric mean over scenarios of a method's contour RMS divided by the
reference's (CCCANTSMC with the paper's gains), seeds paired. Ranks are by mean contour
RMS within each scenario (1 = best); the aggregate rank is the mean of those ranks.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import importlib
import json
import logging
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from contour_env.bench.plots import plot_all
from contour_env.bench.report import _timing_line, print_summary, render_csv, render_markdown
from contour_env.bench.runtime import (
    Progress,
    acrobot_steps_per_s,
    run_timing,
    usable_cpus,
    user_mode,
)
from contour_env.bench.stats import (
    HARM_THRESHOLD,
    N_BOOT,
    REFERENCE,
    SCORES,
    aggregate_ci,
    bootstrap_ci,
    relative_ci,
    summarize_results,
)
from contour_env.control.laws import CONTROLLERS, make_controller
from contour_env.engine import simulate
from contour_env.learn.agents import AGENTS_DIR, REPO_ROOT
from contour_env.learn.atomic import file_in_the_way, replace_problem, unwritable, write_atomic
from contour_env.learn.safe_agent import sha256_file
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import (
    DEFAULT_SUITE_VERSION,
    SUITE_VERSION,
    SUITES,
    Scenario,
    get_scenario,
    get_suite,
    load_suite,
    scenarios_in_split,
)

log = logging.getLogger(__name__)

# The statistics (bench.stats) and the plots (bench.plots) are re-exported here.
__all__ = [
    "Method",
    "classical_methods",
    "evaluate",
    "summarize_results",
    "main",
    "HARM_THRESHOLD",
    "N_BOOT",
    "REFERENCE",
    "SCORES",
    "aggregate_ci",
    "bootstrap_ci",
    "relative_ci",
    "plot_all",
]


@dataclasses.dataclass(frozen=True)
class Method:
    """One entry of the leaderboard.

    ``kind`` is "classical" (a controller of ``contour_env.control.laws`` with ``params``) or
    "agent" (a safe agent folder, an SB3 model file or a Python object with ``predict``,
    acting in the env). ``base`` names the method a do-no-harm check compares against (agents
    only). ``trusted``: the agent may run code from its files (``--trust-agent-code``).
    """

    name: str
    kind: str
    controller: str = "CCCANTSMC"
    params: dict = dataclasses.field(default_factory=dict)
    path: str | None = None
    base: str | None = None
    trusted: bool = False


def classical_methods(suite: int | str | None = None) -> list[Method]:
    """The four controllers with Table 1 gains, and the tuned ones shipped for suite ``suite``
    (default v2: CCCANTSMC-tuned and PID-tuned; v1: CCCANTSMC-tuned)."""
    from contour_env.learn.agents import named_controllers

    out = [Method(name, "classical", name) for name in CONTROLLERS]
    for name, (controller, params) in named_controllers(suite).items():
        out.append(Method(name, "classical", controller, params))
    return out


def agent_suite_version(spec_file: str | Path) -> int:
    """The suite version an agent was trained on: its ``agent.yaml``'s ``suite.version``, else
    the ``config.yaml`` beside it (:func:`agent_suite_record`, the record ``--agent`` is
    checked by); an agent recording none predates the record, and was trained on suite v1."""
    try:
        found = agent_suite_record(spec_file)
    except ValueError:  # no integer: check_agent_suite names it where the agent is scored
        found = None
    return 1 if found is None else found[0]["version"]


def agent_suite_record(path: str | Path, label: str | None = None) -> tuple[dict, str] | None:
    """What agent ``path`` (as ``--agent`` takes it) records of the suite it was trained on,
    and the file recording it: ``({"version", "hash", "scenario_hashes"}, "agent.yaml")``.

    Its ``agent.yaml``'s ``suite`` first, then the ``config.yaml`` beside it (a training run's,
    or the one a converted agent came with: its ``suite``, else its ``suite_version``, as v1's
    runs wrote it). ``hash`` and ``scenario_hashes`` are None where not recorded. None where
    nothing records a suite (an agent from before the record, a zoo run, a ``module:object``).
    A version that is no integer raises ValueError, one line starting with ``label``.
    """
    import yaml

    from contour_env.learn.agents import _resolve_agent_path

    p = _resolve_agent_path(str(path))
    if not p.is_file():
        return None
    files = ([p] if p.suffix in (".yaml", ".yml") else []) + [p.parent / "config.yaml"]
    for f in files:
        try:
            doc = yaml.safe_load(f.read_text()) if f.is_file() else None
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            continue  # a safe agent never reads its config.yaml; an SB3 one failed to load
        if not isinstance(doc, dict):
            continue
        suite = doc.get("suite")
        if isinstance(suite, dict) and suite.get("version") is not None:
            rec = {k: suite.get(k) for k in ("version", "hash", "scenario_hashes")}
        elif doc.get("suite_version") is not None:
            rec = {"version": doc["suite_version"], "hash": None, "scenario_hashes": None}
        else:
            continue
        v = rec["version"]
        digits = str(v).strip().lower().removeprefix("v")
        if isinstance(v, bool) or not isinstance(v, (int, str)) or not digits.isdigit():
            raise ValueError(
                f"{label or repr(str(path))}: its {f.name} records suite version {v!r}; "
                "expected an integer"
            )
        rec["version"] = int(digits)
        rec["hash"] = None if rec["hash"] is None else str(rec["hash"])
        if not isinstance(rec["scenario_hashes"], dict):
            rec["scenario_hashes"] = None
        return rec, f.name
    return None


def check_agent_suite(path: str | Path, suite, label: str) -> None:
    """Refuse, in one line starting with ``label``, an agent recording a suite other than
    ``suite`` (the one the run scores): another version (it names the ``--suite`` to pass), or
    the same version with another hash. The suite's hash covers every scenario, split and
    deterministic flag the agent could be trained on, and a change of those bumps the version
    (docs/benchmark.md), so a hash that differs means scenarios the agent was not trained for.
    An agent recording no suite (:func:`agent_suite_record`) passes."""
    found = agent_suite_record(path, label)
    if found is None:
        return
    rec, src = found
    v = rec["version"]
    if v != suite.version:
        if v in SUITES:
            how = f": pass --suite v{v}"
        else:
            how = f", and there is no suite v{v} (valid: {', '.join(f'v{s}' for s in SUITES)})"
        raise ValueError(
            f"{label}: trained on suite v{v} (its {src} records suite version {v}); "
            f"this run scores suite v{suite.version}{how}"
        )
    if rec["hash"] is not None and rec["hash"] != suite.hash:
        changed = ""
        old = rec["scenario_hashes"]
        if old is not None:
            now = {n: sc.hash for n, sc in suite.scenarios.items()}
            names = sorted(n for n in set(old) | set(now) if str(old.get(n)) != now.get(n))
            more = f" and {len(names) - 3} more" if len(names) > 3 else ""
            changed = f" (scenarios changed: {', '.join(names[:3])}{more})" if names else ""
        raise ValueError(
            f"{label}: trained on suite v{v} of hash {rec['hash']} (its {src} records it); "
            f"this run scores suite v{v} of hash {suite.hash}{changed}, not the scenarios it "
            "was trained on: retrain it on this suite, or score it with the suite file it was "
            "trained on"
        )


def shipped_agents(suite: int | str | None = None) -> list[Method]:
    """The shipped agents (safe format) of suite ``suite`` (default: the default suite, v2):
    ``agents/<name>/agent.yaml`` (the v1 agents) and ``agents/v2/<name>/agent.yaml``, each kept
    where the suite it records (:func:`agent_suite_version`) is the one scored: an agent is
    scored on the suite it was trained for, against that suite's tuned base."""
    version = get_suite(suite).version
    out = []
    if AGENTS_DIR.is_dir():
        specs = sorted(AGENTS_DIR.glob("*/agent.yaml")) + sorted(AGENTS_DIR.glob("v*/*/agent.yaml"))
        for spec in specs:
            if agent_suite_version(spec) == version:
                out.append(agent_method(str(spec)))
    return out


def agent_method(path: str, trusted: bool = False) -> Method:
    """A Method for ``--agent PATH``: a safe agent folder or its ``agent.yaml``; with
    ``trusted`` (``--trust-agent-code``) also an SB3 ``.zip`` (with ``config.yaml`` beside it,
    giving the env's keyword arguments) or ``module:attribute`` naming an object with
    ``predict``. Without it those raise one line saying how to convert the file."""
    from contour_env.learn.agents import load_agent_config

    cfg = load_agent_config(path, trust_agent_code=trusted)
    base = cfg.get("base") or cfg.get("env_kwargs", {}).get("controller", "CCCANTSMC")
    if not isinstance(base, str):
        base = getattr(base, "name", "CCCANTSMC")
    name = cfg.get("name") or Path(path).parent.name or path
    observe = agent_observe(cfg)
    return Method(str(name), "agent", base, {"observe": observe}, path, base, trusted)


def agent_observe(cfg: dict) -> str:
    """What an agent observes (its env_kwargs' ``observe``): "measured", or "true", the
    privileged true state, which an agent file from before the option also observed."""
    from contour_env.envs.config import LEGACY_AGENT_OBSERVE

    legacy = "measured" if "object" in cfg else LEGACY_AGENT_OBSERVE  # module:object: the env's
    return str((cfg.get("env_kwargs") or {}).get("observe", legacy))


def privileged_note(prov: dict) -> str:
    """One paragraph naming the agents that observe the true state (empty if none)."""
    names = prov.get("privileged_agents") or []
    if not names:
        return ""
    return (
        "\nPrivileged observation: " + ", ".join(f"`{n}`" for n in names) + " observe the "
        "plant's true state (`observe='true'`, or trained before the option existed), which "
        "no real controller has; the other agents observe what their base controller "
        "measures.\n"
    )


def select_methods(pool: list[Method], given: list[Method], picked: str | None) -> list[Method]:
    """The methods to score: those of ``pool`` named in ``picked`` (comma-separated, None:
    all), every agent of ``given`` (``--agent``; one whose name is taken gets its file name
    appended, as when both files of a run are scored), and the base controller of every agent
    scored, so that its do-no-harm column is computed."""
    taken = {m.name for m in pool}
    extra: list[Method] = []
    for m in given:
        if m.name in taken and m.path:
            renamed = f"{m.name}_{Path(m.path).stem}"
            if renamed in taken:
                raise ValueError(
                    f"--agent {m.path!r}: methods named {m.name!r} and {renamed!r} (its name "
                    "with its file's) are already scored; is it given a third time?"
                )
            print(
                f"note: --agent {m.path!r}: the name {m.name!r} is taken; scored as {renamed!r}",
                file=sys.stderr,
            )
            m = dataclasses.replace(m, name=renamed)
        if m.name in taken:
            raise ValueError(f"--agent {m.path!r}: a method named {m.name!r} is already scored")
        taken.add(m.name)
        extra.append(m)
    names = set(_pick(picked, [m.name for m in pool + extra], "method"))
    out = [m for m in pool if m.name in names] + extra
    bases = {m.base for m in out if m.kind == "agent" and m.base}
    scored = {m.name for m in out}
    known = scored | {m.name for m in pool}
    for m in out:
        if m.kind == "agent" and m.base and m.base not in known:
            raise ValueError(
                f"agent {m.name!r}: its base {m.base!r} is not a method of this board, so its "
                f"do-no-harm check would compare with nothing; this suite's methods: "
                f"{', '.join(x.name for x in pool if x.kind != 'agent')}"
            )
    return [m for m in pool if m.name in bases - scored] + out


# ---------------------------------------------------------------- running
def _run_classical(
    method: Method, scenario: Scenario, seeds: Sequence[int], record: bool, engine: str = "auto"
):
    ctrl = make_controller(
        method.controller, TwoLinkArm(scenario.params), scenario.dt, **method.params
    )
    return simulate(scenario, ctrl, seeds, record=record, engine=engine)


def _resolve(ref) -> Scenario:
    """Scenarios travel to worker processes by reference: (name, file or None)."""
    if isinstance(ref, Scenario):
        return ref
    name, file = ref
    return get_scenario(name) if file is None else load_suite(file).scenarios[name]


def _engine_used(method: Method, scenario: Scenario, engine: str) -> str:
    """Which simulator ``engine`` runs ``method`` on: "fast", or "numpy" with the reason."""
    if engine != "auto":
        return engine
    from contour_env.engine import compiled as fast
    from contour_env.learn.agents import named_controllers

    name, params = method.controller, method.params
    if method.kind == "agent":
        name, params = named_controllers().get(name, (name, {}))
    try:
        ctrl = make_controller(name, TwoLinkArm(scenario.params), scenario.dt, **params)
    except (ValueError, TypeError) as exc:
        return f"unknown ({exc})"
    why = fast.unsupported_reason(scenario, ctrl)
    return "fast" if why is None else f"numpy ({why})"


def _job(args) -> tuple[str, str, dict, dict | None, dict]:
    """One (method, scenario) cell: its scores per seed, the first seed's trajectory if
    recorded, and where the time went (``info``: start time, seconds, worker pid, engine)."""
    from contour_env.engine import notice

    method, ref, seeds, record, engine = args
    t_start, t0 = time.time(), time.perf_counter()
    compiled_before = notice.compiled_in_process()
    scenario = _resolve(ref)
    if method.kind == "classical":
        res = _run_classical(method, scenario, seeds, record, engine)
        m = {k: np.asarray(v, dtype=float) for k, v in res.metrics.items()}
        m["residual_share"] = np.full(len(seeds), np.nan)
    else:
        from contour_env.learn.agents import run_agent

        res, share = run_agent(
            method.path,
            scenario,
            seeds,
            record=record,
            engine=engine,
            trust_agent_code=method.trusted,
        )
        m = {k: np.asarray(v, dtype=float) for k, v in res.metrics.items()}
        m["residual_share"] = np.asarray(share, dtype=float)
    for k in SCORES:  # a score the engine does not accumulate (saturation share) is NaN
        m.setdefault(k, np.full(len(seeds), np.nan))
    traj = None
    if record and res.trajectories is not None:
        traj = {k: v[:1] for k, v in res.trajectories.items() if k != "t"}
        traj["t"] = res.trajectories["t"]
    info = {
        "method": method.name,
        "scenario": scenario.name,
        "kind": method.kind,
        "n_seeds": len(seeds),
        "start": t_start,
        "seconds": time.perf_counter() - t0,
        "pid": os.getpid(),
        "engine": _engine_used(method, scenario, engine),
        # this job compiled the simulator (a cold numba cache): its seconds include that
        "compiled": notice.compiled_in_process() and not compiled_before,
    }
    return method.name, scenario.name, m, traj, info


def seeds_per_scenario(
    scenarios: Sequence[Scenario], n_seeds: int | None, first_seed: int = 0
) -> dict[str, list[int]]:
    """The seeds each scenario is scored on: one (``first_seed``) for a deterministic scenario,
    else ``n_seeds`` of them, or, with ``n_seeds=None``, the count the suite writes for the
    scenario (``Scenario.n_seeds`` where the suite gives one; 10 otherwise)."""
    out = {}
    for sc in scenarios:
        if is_deterministic(sc):
            n = 1
        elif n_seeds is not None:
            n = n_seeds
        else:
            n = int(getattr(sc, "n_seeds", None) or DEFAULT_SEEDS)
        out[sc.name] = list(range(first_seed, first_seed + n))
    return out


DEFAULT_SEEDS = 10
_DETERMINISTIC: dict[str, bool] = {}


def is_deterministic(scenario: Scenario) -> bool:
    """Whether the scenario's episodes do not depend on the seed.

    The suite's own flag (``Scenario.deterministic``) where it has one; otherwise found by
    running CCCANTSMC on seeds 0 and 1 and comparing every score exactly (cached by hash).
    """
    flag = getattr(scenario, "deterministic", None)
    if flag is not None:
        return bool(flag)
    key = scenario.hash
    if key not in _DETERMINISTIC:
        ctrl = make_controller(REFERENCE, TwoLinkArm(scenario.params), scenario.dt)
        res = simulate(scenario, ctrl, [0, 1], engine="auto")
        _DETERMINISTIC[key] = all(
            np.array_equal(v[0], v[1], equal_nan=True) for v in res.metrics.values()
        )
    return _DETERMINISTIC[key]


def evaluate(
    methods: Sequence[Method],
    scenarios: Sequence[Scenario],
    seeds: Sequence[int] | dict[str, Sequence[int]],
    workers: int = 1,
    record_scenarios: Sequence[str] = (),
    progress: bool = True,
    engine: str = "auto",
    timings: list | None = None,
    ray_address: str | None = None,
    seed_block: int | None = None,
) -> tuple[dict, dict]:
    """Run every method on every scenario with the given seeds (one list for all, or a
    mapping scenario name -> seeds, as :func:`seeds_per_scenario` gives).

    Returns ``(scores, trajectories)``: ``scores[method][scenario][metric]`` is an array over
    seeds; ``trajectories[method][scenario]`` holds the first seed's recorded run for the
    scenarios in ``record_scenarios``. ``timings``, if given, gets one dict per job (method,
    scenario, start time, seconds, worker pid, engine used). ``progress`` shows a bar on a
    terminal and a plain line on stderr every 10 s otherwise. ``ray_address`` (not None) runs
    the jobs as Ray tasks instead of worker processes, see :func:`_ray_jobs`.
    """
    refs = [getattr(sc, "_ref", (sc.name, None)) for sc in scenarios]
    per = seeds if isinstance(seeds, dict) else {sc.name: seeds for sc in scenarios}
    jobs = [
        (m, ref, list(per[sc.name]), sc.name in record_scenarios, engine)
        for sc, ref in zip(scenarios, refs, strict=True)
        for m in methods
    ]
    scores: dict = {m.name: {} for m in methods}
    trajs: dict = {m.name: {} for m in methods}
    label = f"leaderboard: {len(methods)} methods x {len(scenarios)} scenarios, jobs"

    def consume(it):
        with Progress(len(jobs), label, enabled=progress) as bar:
            for r in it:
                bar.advance()
                if timings is not None:
                    timings.append(r[4])
                yield r[:4]

    if ray_address is not None:
        for mname, sname, m, tr in consume(_ray_jobs(jobs, ray_address, workers, seed_block)):
            scores[mname][sname] = m
            if tr is not None:
                trajs[mname][sname] = tr
    elif workers > 1 and len(jobs) > 1:
        _warm_parent(methods)
        with ProcessPoolExecutor(max_workers=workers, initializer=_one_torch_thread) as pool:
            # Longest jobs first (agents, then numpy fallbacks), so no worker idles at the end.
            futures = [pool.submit(_job, j) for j in sorted(jobs, key=_job_cost, reverse=True)]
            for mname, sname, m, tr in consume(f.result() for f in as_completed(futures)):
                scores[mname][sname] = m
                if tr is not None:
                    trajs[mname][sname] = tr
    else:
        for mname, sname, m, tr in consume(map(_job, jobs)):
            scores[mname][sname] = m
            if tr is not None:
                trajs[mname][sname] = tr
    return scores, trajs


def _one_torch_thread() -> None:
    """A worker's initializer: one torch thread per worker process. The policies' row-by-row
    calls are far too small to share out, and two threads per worker on a core each only add
    their synchronisation (same actions, bit for bit: a row's matrix product is one thread's)."""
    import sys

    torch = sys.modules.get("torch")  # imported by _warm_parent when agents are scored
    if torch is not None:
        torch.set_num_threads(1)


def _job_cost(job) -> float:
    """A rough cost of a job, for ordering: episode-ticks, x20 for an agent (the policy runs
    every agent period), x10 where the scenario falls back to the numpy engine."""
    method, ref, seeds, _, engine = job
    sc = _resolve(ref)
    cost = len(seeds) * sc.n_ticks * (20.0 if method.kind == "agent" else 1.0)
    return cost * (1.0 if _engine_used(method, sc, engine) == "fast" else 10.0)


def _warm_parent(methods) -> None:
    """Import what the workers need before they fork from this process, so each does not
    import it again on its first job: torch and the agents' loaders when agents are scored.
    Each worker loads the compiled kernels at its first job, or on a cold cache compiles
    them (both at once, on their own cores): compiling here first would not end sooner, since
    one kernel, the lane kernel, takes most of that time on one core."""
    if any(m.kind == "agent" for m in methods):
        try:
            importlib.import_module("torch")
            importlib.import_module("contour_env.envs.env")
        except ImportError:  # an agent that needs neither still runs
            pass


def _ray_jobs(jobs: list, address: str, workers: int, seed_block: int | None):
    """The results of :func:`_job` for ``jobs``, in order, computed as Ray tasks: each
    (method, scenario) job split into blocks of ``seed_block`` seeds (None: one block), one
    task per (method, scenario, seed block), the blocks joined in seed order. An episode
    depends on its seed only, so the scores are bitwise those of the local run.

    ``address`` "" starts a local Ray instance of ``workers`` CPUs (shut down after); else it
    is ``ray.init``'s address of a running cluster ("auto", "HOST:PORT", "ray://HOST:PORT").
    Suite scenarios travel by name; those of a ``--scenario-file`` as objects (a worker node
    need not have the file).
    """
    try:
        import ray
    except ImportError:
        raise ValueError("--ray needs Ray: pip install -e '.[distributed]'") from None
    started = not ray.is_initialized()
    if started and address:
        try:
            ray.init(address=address)
        except ConnectionError:  # "auto" with no cluster running here
            raise ValueError(
                f"--ray {address!r}: Ray finds no running cluster here; start one with ray "
                "start --head, or give its address (HOST:PORT)"
            ) from None
    elif started:
        os.environ.setdefault("RAY_worker_niceness", "0")  # as the worker processes (Ray: 15)
        ray.init(num_cpus=workers, include_dashboard=False)
    try:
        task = ray.remote(num_cpus=1)(_job)
        tasks = []
        for method, ref, seeds, record, engine in jobs:
            sc = ref if ref[1] is None else ray.put(_resolve(ref))
            n = seed_block or len(seeds)
            blocks = [seeds[i : i + n] for i in range(0, len(seeds), n)]
            # The first block records (the trajectory kept is the first seed's).
            tasks.append(
                [
                    task.remote((method, sc, b, record and i == 0, engine))
                    for i, b in enumerate(blocks)
                ]
            )
        for parts in tasks:
            yield _join_blocks(ray.get(parts))
    finally:
        if started:
            ray.shutdown()


def _join_blocks(parts: list) -> tuple:
    """One job's result from its seed blocks' results (in seed order)."""
    mname, sname, _, traj, info = parts[0]
    m = {k: np.concatenate([p[2][k] for p in parts]) for k in parts[0][2]}
    info = {
        **info,
        "n_seeds": sum(p[4]["n_seeds"] for p in parts),
        "seconds": sum(p[4]["seconds"] for p in parts),
        "tasks": len(parts),
        # any block's worker compiled: the job's time includes it (and which workers did)
        "compiled": any(p[4].get("compiled") for p in parts),
        "compiled_pids": sorted({p[4]["pid"] for p in parts if p[4].get("compiled")}),
    }
    return mname, sname, m, traj, info


# ---------------------------------------------------------------- provenance and output
def provenance(methods, scenarios, seeds, suite_path: str, scenario_files=()) -> dict:
    def git(*a):
        try:
            return (
                subprocess.run(
                    ["git", *a], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10
                ).stdout.strip()
                or None
            )
        except (OSError, subprocess.SubprocessError):
            return None

    versions = {}
    for pkg in ("contour_env", "numpy", "gymnasium", "stable_baselines3", "torch", "matplotlib"):
        try:
            versions[pkg] = importlib.import_module(pkg).__version__
        except Exception:  # noqa: BLE001 - a missing optional package is recorded as absent
            versions[pkg] = None
    return {
        "git_commit": git("rev-parse", "HEAD"),
        "git_dirty": bool(git("status", "--porcelain")),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "packages": versions,
        "numpy_simd": numpy_simd(),
        "suite_version": SUITE_VERSION,
        "suite_file": _display_path(suite_path),
        "scenario_hashes": {sc.name: sc.hash for sc in scenarios},
        "seeds": list(seeds),
        "methods": [_method_record(m) for m in methods],
        "agent_files": agent_file_hashes(methods),
        "scenario_files": {_display_path(f): sha256_file(f) for f in dict.fromkeys(scenario_files)},
        "command": " ".join(sys.argv),
    }


def numpy_simd() -> list[str] | None:
    """The SIMD targets numpy runs its math kernels on here, its baseline first (its AVX-512
    ones round a few results differently from its AVX2 ones, so boards from machines with
    other targets differ in the last bits: docs/benchmark.md, "Floating-point sensitivity");
    None where numpy does not say."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:
        return None
    features = getattr(umath, "__cpu_features__", {})
    dispatch = [t for t in getattr(umath, "__cpu_dispatch__", []) if features.get(t)]
    return list(getattr(umath, "__cpu_baseline__", [])) + dispatch


def _method_record(m: Method) -> dict:
    """A method as the provenance records it: an agent file relative to the repository."""
    d = dataclasses.asdict(m)
    if m.path and Path(m.path).exists():
        d["path"] = _display_path(m.path)
    return d


def _display_path(path) -> str:
    """``path`` relative to the repository when inside it (as ``sha256sum -c`` reads it from
    the repository root), else absolute."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(REPO_ROOT))
    except ValueError:
        return str(p)


def agent_file_hashes(methods) -> dict[str, dict[str, str]]:
    """method name -> {file: sha256} for every file each scored agent was read from."""
    from contour_env.learn.agents import agent_files

    return {
        m.name: {_display_path(f): sha256_file(f) for f in agent_files(m.path)}
        for m in methods
        if m.kind == "agent" and m.path
    }


# ---------------------------------------------------------------- command line
def _pick(names: str | None, valid: Sequence[str], what: str) -> list[str]:
    import difflib

    if names is None:
        return list(valid)
    out = []
    for n in [x.strip() for x in names.split(",") if x.strip()]:
        if n not in valid:
            near = difflib.get_close_matches(n, list(valid), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValueError(f"unknown {what} {n!r}{hint}; valid: {', '.join(valid)}")
        if n not in out:  # named twice: scored once (the headline weighs each scenario once)
            out.append(n)
    return out


def _add_selection_args(ap: argparse.ArgumentParser) -> None:
    """What to score: methods, scenarios (split, suite, own files) and seeds."""
    ap.add_argument(
        "--methods",
        help="comma-separated method names (default: all); --agent files are always scored",
    )
    ap.add_argument("--scenarios", help="comma-separated scenario names (default: the split)")
    ap.add_argument(
        "--split",
        default=None,
        choices=["all", "train", "validation", "test"],
        help="suite split to score (default: all; with --scenario-file and no --scenarios: "
        "only the files' scenarios, unless --split is given)",
    )
    ap.add_argument(
        "--suite",
        default=f"v{DEFAULT_SUITE_VERSION}",
        choices=[f"v{v}" for v in sorted(SUITES)],
        help=f"suite version (default: v{DEFAULT_SUITE_VERSION}; v1 is the suite of the v1 "
        "leaderboard and its agents)",
    )
    ap.add_argument(
        "--scenario-file",
        action="append",
        default=[],
        help="a YAML file of your own scenario(s) to score (repeatable)",
    )
    ap.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="seeds per scenario (default: the count the suite gives each scenario, "
        f"{DEFAULT_SEEDS} where it gives none); a deterministic scenario is scored once",
    )
    ap.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")


def _add_agent_args(ap: argparse.ArgumentParser) -> None:
    """Which agents to score besides the classical methods."""
    ap.add_argument(
        "--agent",
        action="append",
        default=[],
        help="a safe agent folder (agent.yaml, policy.safetensors; see train/train.py "
        "--convert) or, with --trust-agent-code, an SB3 model .zip (with config.yaml beside "
        "it), an rl-baselines3-zoo run folder (logs/ppo/ContourTracking-v0_1) or "
        "module:object with predict(); repeatable",
    )
    ap.add_argument(
        "--trust-agent-code",
        action="store_true",
        help="allow --agent files that run code when loaded (SB3 .zip, .pkl, module:object)",
    )
    ap.add_argument("--no-agents", action="store_true", help="skip the shipped agents")


def _add_run_args(ap: argparse.ArgumentParser) -> None:
    """Where the output goes and how the run is executed, shown and timed."""
    ap.add_argument("--out", default="out/leaderboard", help="output folder")
    ap.add_argument(
        "--force",
        action="store_true",
        help="replace an earlier board's output folder (one holding leaderboard.json)",
    )
    ap.add_argument(
        "--workers",
        type=int,
        default=min(2, usable_cpus()),
        help="worker processes (default: up to 2)",
    )
    ap.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run the (method, scenario, seed block) jobs as Ray tasks: alone, on a local Ray "
        "instance of --workers CPUs; with ADDRESS (auto, HOST:PORT), on that cluster",
    )
    ap.add_argument(
        "--seed-block",
        type=int,
        metavar="N",
        help="with --ray: seeds per task (default: all of a scenario's seeds in one task)",
    )
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ap.add_argument(
        "--engine",
        default="auto",
        choices=["auto", "numpy", "fast", "v0.1"],
        help="simulator: the compiled one where it supports the scenario (auto, "
        "default), numpy only, compiled only, or the engine release 0.1 picked per scenario "
        "(v0.1; what auto means for --suite v1, so its published numbers reproduce)",
    )
    ap.add_argument(
        "--quiet",
        action="store_true",
        help="no progress (default: a bar on a terminal, else a plain line every 10 s)",
    )
    ap.add_argument(
        "--acrobot",
        type=int,
        default=10_000,
        metavar="STEPS",
        help="Acrobot-v1 steps timed before and after the run (their mean rate is the yardstick), "
        "to report the wall time in Acrobot-step equivalents (default 10000; 0: skip)",
    )


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python eval/leaderboard.py",
        description="Score every method on the scenario suite and write the leaderboard.",
    )
    _add_selection_args(ap)
    _add_agent_args(ap)
    _add_run_args(ap)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _main(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _check_args(args) -> None:
    """One line naming a bad ``--seeds``, ``--first-seed``, ``--acrobot``, ``--workers``,
    ``--seed-block``, a ``--trust-agent-code`` with no ``--agent`` or a ``--ray`` address
    where no cluster answers."""
    from contour_env.model.scenarios import MAX_SEEDS

    if args.seeds is not None and not 1 <= args.seeds <= MAX_SEEDS:
        raise ValueError(f"--seeds must be in 1..{MAX_SEEDS}, got {args.seeds}")
    if args.first_seed < 0:
        raise ValueError(f"--first-seed must be a non-negative integer, got {args.first_seed}")
    if args.acrobot < 0:
        raise ValueError(f"--acrobot must be >= 0 steps (0: not timed), got {args.acrobot}")
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    cpus = usable_cpus()
    if args.workers > cpus and not args.ray:  # each a process (a local Ray's too); a cluster's own
        raise ValueError(
            f"--workers must be at most {cpus} (the CPUs this process may use), got {args.workers}"
        )
    if args.trust_agent_code and not args.agent:
        raise ValueError(
            "--trust-agent-code applies to --agent files (the shipped agents are safe agent "
            "folders), and no --agent is given"
        )
    if args.seed_block is not None and (args.ray is None or args.seed_block < 1):
        raise ValueError(f"--seed-block must be >= 1 and needs --ray, got {args.seed_block}")
    if args.ray:  # a cluster's address: ray.init would retry an unreachable one for minutes
        from contour_env.learn.sweep import UsageError, check_ray_address

        try:
            check_ray_address(args.ray, "--ray")
        except UsageError as exc:
            raise ValueError(str(exc)) from None


def _check_out(args) -> Path:
    """The output folder; one line if it is a non-empty folder (without ``--force``), a file,
    the working folder or one above it, or (with ``--force``) a non-empty folder that is not
    an earlier board's (no ``leaderboard.json``). Checked after the methods and scenarios, so
    a bad name is reported first."""
    out = Path(args.out)
    blocker = file_in_the_way(out)
    if blocker is not None:
        where = "" if blocker == out else f": {str(blocker)!r}"
        raise ValueError(f"--out {str(out)!r}{where} is a file; expected a folder")
    denied = unwritable(out)
    if denied is not None:
        raise ValueError(f"--out {str(out)!r}: {str(denied[0])!r} cannot be written ({denied[1]})")
    if out.exists() and any(out.iterdir()) and not args.force:
        raise ValueError(
            f"output folder {str(out)!r} exists and is not empty; pass --force to overwrite it"
        )
    # The board's folder is replaced whole: never the working folder or one above it, and with
    # --force only an earlier board's folder.
    problem = replace_problem(out, ("leaderboard.json",), "an earlier leaderboard's folder")
    if problem is not None:
        raise ValueError(f"--out {str(out)!r}: {problem}")
    return out


def _resolve_methods(args) -> list[Method]:
    """The classical methods of the suite, the shipped agents (unless ``--no-agents``) and the
    ``--agent`` files, narrowed to ``--methods``. An agent recording another suite than the
    one scored is one line (:func:`check_agent_suite`), before anything is scored."""
    chosen = get_suite(args.suite)
    methods = classical_methods(args.suite)
    if not args.no_agents:
        methods += shipped_agents(args.suite)
    given = []
    for p in args.agent:
        given.append(agent_method(p, args.trust_agent_code))
        check_agent_suite(p, chosen, f"--agent {p!r}")
    picked = select_methods(methods, given, args.methods)
    for m in picked:  # the agents found under agents/: kept by version, checked by hash
        if m.kind == "agent" and m.path and all(m.path != g.path for g in given):
            check_agent_suite(m.path, chosen, f"agent {_display_path(m.path)!r}")
    return picked


def _resolve_scenarios(args, chosen) -> tuple[list[Scenario], dict[str, str]]:
    """The scenarios to score (``--scenarios`` of the split of suite ``chosen``, then those of
    every ``--scenario-file``) and each one's split ("custom" for a file's)."""
    splits = dict(chosen.splits)
    scenarios: list[Scenario] = []
    if args.scenarios is not None or args.split is not None or not args.scenario_file:
        split = args.split or "all"
        pool = scenarios_in_split(split, suite=chosen.version)
        for n in (args.scenarios or "").split(","):
            n = n.strip()
            other = [v for v in SUITES if n in SUITES[v].scenarios and v != chosen.version]
            if n and n not in pool and n in chosen.scenarios:
                raise ValueError(
                    f"scenario {n!r} is in the {splits[n]} split of suite v{chosen.version}, "
                    f"not --split {split}: pass --split {splits[n]} or --split all"
                )
            if n and n not in pool and other:
                raise ValueError(
                    f"scenario {n!r} is in suite v{other[0]}, not v{chosen.version}; "
                    f"pass --suite v{other[0]}"
                )
        picked = _pick(args.scenarios, pool, "scenario")
        scenarios = [get_scenario(n, suite=chosen.version) for n in picked]
    for f in args.scenario_file:
        suite = load_suite(f)
        for n, sc in suite.scenarios.items():
            if any(s.name == n for s in scenarios):  # the scores are kept by name
                raise ValueError(
                    f"--scenario-file {f!r}: a scenario named {n!r} is scored already (from the "
                    "suite or an earlier file); rename it"
                )
            object.__setattr__(sc, "_ref", (n, str(Path(f).resolve())))
            scenarios.append(sc)
            splits[n] = "custom"
    return scenarios, splits


def _paper_table(scenarios: Sequence[Scenario], record: bool):
    """``(rows, results)`` of the paper's Table 2 when the paper scenario is scored unchanged,
    else ``(None, None)``."""
    if any(s.name == "paper" for s in scenarios) and get_scenario("paper").hash == next(
        s.hash for s in scenarios if s.name == "paper"
    ):
        from contour_env.bench.paper import run_paper_table, table_rows

        paper_results = run_paper_table("paper", record=record)
        return table_rows(paper_results), paper_results
    return None, None


def _run_provenance(args, methods, scenarios, seeds, per_seeds, deterministic, chosen) -> dict:
    """:func:`provenance` with the run's seeds, deterministic scenarios, suite, privileged
    agents and Ray settings."""
    prov = provenance(methods, scenarios, seeds, str(load_suite().path), args.scenario_file)
    prov["seeds_per_scenario"] = per_seeds
    prov["deterministic_scenarios"] = deterministic
    prov["suite_version"], prov["suite_file"] = chosen.version, _display_path(chosen.path)
    prov["suite_hash"] = chosen.hash
    prov["privileged_agents"] = [
        m.name for m in methods if m.kind == "agent" and m.params.get("observe") == "true"
    ]
    if args.ray is not None:
        prov["ray"] = {"address": args.ray or "local", "seed_block": args.seed_block}
    return prov


def _write_outputs(out: Path, args, run: dict, clock: dict) -> tuple[dict, list]:
    """Write the plots, leaderboard.json, .md and .csv into a fresh folder beside ``out``, then
    swap it in for ``out``. ``run`` holds the results (summary, scores, trajs, paper_rows,
    paper_results, prov); ``clock`` the phase marks. Returns ``(timing, plots)``."""
    summary, scores, prov, paper_rows = run["summary"], run["scores"], run["prov"], run["paper"]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        # mkdtemp makes the folder 0700; the leaderboard is the user's, with their umask.
        os.chmod(tmp, user_mode())
        plots = (
            []
            if args.no_plots
            else plot_all(
                summary, scores, run["trajs"], tmp, run["paper_results"], seed=args.first_seed
            )
        )
        t_plots = time.perf_counter()
        phases = {
            "setup_s": clock["setup"] - clock["start"],
            "evaluate_s": clock["eval"] - clock["setup"],
            "paper_table_s": clock["paper"] - clock["eval"],
            "plots_s": t_plots - clock["paper"],
        }
        timing = run_timing(
            t_plots - clock["start"],
            phases,
            clock["jobs"],
            clock["eval_wall"],
            args.acrobot,
            clock["acrobot_start"],
        )
        doc = {
            "provenance": prov,
            "timing": timing,
            "summary": summary,
            "paper_table2": paper_rows,
            "plots": [{"file": f, "caption": c} for f, c in plots],
            "raw": {
                m: {s: {k: v.tolist() for k, v in d.items()} for s, d in per.items()}
                for m, per in scores.items()
            },
        }
        write_atomic(tmp / "leaderboard.json", json.dumps(doc, indent=1, allow_nan=True))
        write_atomic(
            tmp / "leaderboard.md",
            render_markdown(summary, paper_rows, prov, plots, timing) + privileged_note(prov),
        )
        write_atomic(tmp / "leaderboard.csv", render_csv(summary))
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return timing, plots


def nonfinite_lines(scores: dict, metric: str = "contour_rms") -> list[str]:
    """One warning line per scenario where a method's ``metric`` is not finite in some
    episode (the arm diverged: a scenario file whose start or world the controller cannot
    hold), naming the methods and how many of their episodes; the tables show nan or inf
    there."""
    bad: dict[str, list[str]] = {}
    for method, per in scores.items():
        for scenario, metrics in per.items():
            v = np.asarray(metrics.get(metric, []), dtype=float)
            n = int(np.count_nonzero(~np.isfinite(v)))
            if n:
                bad.setdefault(scenario, []).append(f"{method} {n}/{v.size}")
    return [
        f"warning: scenario {sc!r}: {metric} is not finite in episodes of {', '.join(ms)} "
        "(the arm diverged; its tables show nan or inf: check the scenario's q0 and world)"
        for sc, ms in bad.items()
    ]


def _print_report(summary: dict, prov: dict, timing: dict, out: Path, args, plots) -> None:
    """The terminal summary, the privileged-agents note, the Acrobot line and what was written."""
    print_summary(summary)
    if prov["privileged_agents"]:
        print(privileged_note(prov).strip())
    line = _timing_line(timing).strip()
    if line:
        print(line)
    print(
        f"wrote {out}/leaderboard.md, leaderboard.csv, leaderboard.json"
        + ("" if args.no_plots else f" and {len(plots)} PNG plots")
    )


def _main(args) -> int:
    _check_args(args)
    t_start = time.perf_counter()
    methods = _resolve_methods(args)
    if not methods:
        raise ValueError(f"--methods {args.methods!r} names no method, and no --agent is given")
    chosen = get_suite(args.suite)
    scenarios, splits = _resolve_scenarios(args, chosen)
    if not scenarios:
        raise ValueError(
            f"--scenarios {args.scenarios!r} names no scenario, and no --scenario-file is given"
        )
    per_seeds = seeds_per_scenario(scenarios, args.seeds, args.first_seed)
    out = _check_out(args)
    deterministic = [s.name for s in scenarios if is_deterministic(s)]
    seeds = max(per_seeds.values(), key=len)
    record = ["paper"] if any(s.name == "paper" for s in scenarios) else [scenarios[0].name]
    setup_s = time.perf_counter() - t_start
    # Acrobot at the start and at the end (on a shared machine the load moves during a run),
    # once every input is checked; its own seconds are not in the board's wall time.
    acrobot_start = acrobot_steps_per_s(args.acrobot) if args.acrobot > 0 else None
    now = time.perf_counter()
    clock = {"start": now - setup_s, "acrobot_start": acrobot_start, "setup": now}
    clock["eval_wall"], clock["jobs"] = time.time(), []
    scores, trajs = evaluate(
        methods,
        scenarios,
        per_seeds,
        workers=args.workers,
        record_scenarios=() if args.no_plots else record,
        progress=not args.quiet,
        engine="v0.1" if args.engine == "auto" and chosen.version == 1 else args.engine,
        timings=clock["jobs"],
        ray_address=args.ray,
        seed_block=args.seed_block,
    )
    clock["eval"] = time.perf_counter()
    summary = summarize_results(
        scores, methods, [s.name for s in scenarios], splits, deterministic=deterministic
    )
    paper_rows, paper_results = _paper_table(scenarios, record=not args.no_plots)
    clock["paper"] = time.perf_counter()

    prov = _run_provenance(args, methods, scenarios, seeds, per_seeds, deterministic, chosen)
    run = {
        "summary": summary,
        "scores": scores,
        "trajs": trajs,
        "paper": paper_rows,
        "paper_results": paper_results,
        "prov": prov,
    }
    timing, plots = _write_outputs(out, args, run, clock)
    _print_report(summary, prov, timing, out, args, plots)
    for line in nonfinite_lines(scores):
        print(line, file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
