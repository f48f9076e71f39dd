"""What a long command shows while it runs, and the yardstick its wall time is read against.

* :class:`Progress`: rich's bar when stderr is a terminal; otherwise (a log file, a pipe, CI) a
  plain line on stderr at least every ``every_s`` seconds (10 by default) and at the end, since
  rich draws a bar that is not a terminal only once, at 100 %.
* :func:`acrobot_steps_per_s`: Gymnasium's Acrobot-v1 ``env.step`` calls per second with random
  actions, the anchor of the project's speed figures: a wall time times this rate is the run's
  cost in "Acrobot-step equivalents", comparable across machines when both are measured in the
  same run.
* :func:`usable_cpus`: the CPUs this process may run on (its affinity mask, as ``taskset`` or a
  container's cpuset sets it), which bounds the worker processes a command starts;
* :func:`user_mode`: the permission bits a new folder gets under the user's umask
  (``tempfile.mkdtemp`` makes 0700 ones);
* :func:`run_timing`: where a leaderboard run's time went (per job, per engine, worker
  start-up) and its cost in Acrobot-step equivalents.
"""

from __future__ import annotations

import os
import sys
import threading
import time

import numpy as np

__all__ = [
    "Progress",
    "acrobot_steps_per_s",
    "usable_cpus",
    "user_mode",
    "run_timing",
    "GOAL_ACROBOT_STEPS",
]


class Progress:
    """Count done items of ``total``; use as a context manager and call :meth:`advance`.

    ``enabled=False`` shows nothing. ``plain`` forces the plain lines (None: plain unless
    ``stream`` is a terminal).
    """

    def __init__(
        self,
        total: int,
        label: str,
        every_s: float = 10.0,
        enabled: bool = True,
        stream=None,
        plain: bool | None = None,
    ) -> None:
        if not every_s > 0:
            raise ValueError(f"Progress.every_s must be > 0, got {every_s!r}")
        self.total, self.label, self.every_s, self.enabled = int(total), label, every_s, enabled
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.plain = (not isatty()) if plain is None else plain
        self.done = 0
        self._t0 = 0.0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._bar = None

    # ------------------------------------------------------------------ plain lines
    def line(self) -> str:
        """The plain progress line: ``label: done/total (pct), elapsed, time left``."""
        el = time.perf_counter() - self._t0
        with self._lock:
            done = self.done
        pct = 100.0 * done / self.total if self.total else 100.0
        left = f", ~{el / done * (self.total - done):.0f} s left" if 0 < done < self.total else ""
        return f"{self.label}: {done}/{self.total} ({pct:.0f} %), {el:.0f} s{left}"

    def _emit(self) -> None:
        print(self.line(), file=self.stream, flush=True)

    def _tick(self) -> None:
        while not self._stop.wait(self.every_s):
            self._emit()

    # ------------------------------------------------------------------ protocol
    def __enter__(self) -> Progress:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop(*exc)

    def start(self) -> Progress:
        """Begin showing progress (what ``with`` does); returns self."""
        self._t0 = time.perf_counter()
        if not self.enabled:
            return self
        if self.plain:
            self._emit()
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()
        else:
            from rich.console import Console
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(transient=False, console=Console(file=self.stream))
            self._bar.__enter__()
            self._task = self._bar.add_task(self.label, total=self.total)
        return self

    def advance(self, n: int = 1) -> None:
        with self._lock:
            self.done += n
        if self._bar is not None:
            self._bar.advance(self._task, n)

    def stop(self, *exc) -> None:
        """End it: the last plain line, or the bar closed."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
            self._emit()
        if self._bar is not None:
            self._bar.__exit__(*(exc or (None, None, None)))
            self._bar = None


def acrobot_steps_per_s(steps: int = 10_000, seed: int = 0) -> float:
    """Acrobot-v1 ``env.step`` calls per second (random actions, reset on done), timed after
    a warm-up of 500 steps."""
    import gymnasium as gym

    env = gym.make("Acrobot-v1")
    env.reset(seed=seed)
    env.action_space.seed(seed)

    def go(k: int) -> None:
        for _ in range(k):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                env.reset()

    go(500)
    t0 = time.perf_counter()
    go(steps)
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def usable_cpus() -> int:
    """The CPUs this process may run on: ``os.process_cpu_count()`` where Python has it (3.13:
    the affinity mask, or ``PYTHON_CPU_COUNT``), else the affinity mask where the OS has one
    (Linux), else ``os.cpu_count()``; at least 1. CPU quotas (``docker --cpus``) are not
    read."""
    if hasattr(os, "process_cpu_count"):
        return max(1, os.process_cpu_count() or 1)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def user_mode(folder: bool = True) -> int:
    """The mode a new folder (or file) gets from ``mkdir`` (``open``) under the current umask."""
    mask = os.umask(0)
    os.umask(mask)
    return (0o777 if folder else 0o666) & ~mask


#: Issue 15's goal for the default leaderboard: wall time x Acrobot-v1 steps/s.
GOAL_ACROBOT_STEPS = 1.3e6


def run_timing(
    wall_s: float,
    phases: dict,
    jobs: list[dict],
    t_eval_wall: float,
    acrobot_steps: int,
    acrobot_start: float | None = None,
) -> dict:
    """Where the run's time went, and its cost in Acrobot-step equivalents.

    ``jobs`` are :func:`evaluate`'s per-job timings; per worker process, the time from the
    start of the evaluation to its first job is its start-up. Acrobot-v1 is measured here, in
    the same run, over ``acrobot_steps`` steps (0: not measured), after the run and, given
    ``acrobot_start`` (the rate measured before it), the figure uses the mean of the two,
    since on a shared machine the load can change during a run."""
    by_kind: dict[str, float] = {}
    by_engine: dict[str, float] = {}
    first: dict[int, float] = {}
    for j in jobs:
        by_kind[j["kind"]] = by_kind.get(j["kind"], 0.0) + j["seconds"]
        eng = j["engine"].split(" ")[0]
        by_engine[eng] = by_engine.get(eng, 0.0) + j["seconds"]
        first[j["pid"]] = min(first.get(j["pid"], np.inf), j["start"] - t_eval_wall)
    end = acrobot_steps_per_s(acrobot_steps) if acrobot_steps > 0 else None
    rates = [r for r in (acrobot_start, end) if r is not None]
    rate = float(np.mean(rates)) if rates else None
    slowest = sorted(jobs, key=lambda j: -j["seconds"])[:10]
    return {
        "wall_s": wall_s,
        "phases": phases,
        "job_seconds_by_kind": by_kind,
        "job_seconds_by_engine": by_engine,
        "worker_first_job_after_s": sorted(first.values()),
        "numpy_fallbacks": sorted(
            f"{j['method']} on {j['scenario']}: {j['engine']}"
            for j in jobs
            if j["engine"] != "fast"
        ),
        "slowest_jobs": [
            {k: j[k] for k in ("method", "scenario", "seconds", "engine")} for j in slowest
        ],
        "acrobot_steps_per_s": rate,
        "acrobot_steps_per_s_start_end": [acrobot_start, end],
        "acrobot_step_equivalents": None if rate is None else wall_s * rate,
        # jobs that compiled the simulator first (a cold numba cache): the goal is a warm run's
        "compiled_jobs": sum(bool(j.get("compiled")) for j in jobs),
        "goal_acrobot_step_equivalents": GOAL_ACROBOT_STEPS,
        "jobs": jobs,
    }
