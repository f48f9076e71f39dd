"""Run folders: the learning curve, checkpoints, provenance, config.yaml, and exporting an agent.

One run (one seed) writes ``DIR/<name>_seed<k>/`` (see :mod:`contour_env.learn.training`). The
layout is this project's, not rl-baselines3-zoo's ``logs/<algo>/<env>_<id>/`` with
``<env>/config.yml`` and ``args.yml`` (``ExperimentManager.create_log_folder`` /
``_save_config``, ``rl_zoo3.utils.get_latest_run_id``): the leaderboard and
:func:`contour_env.learn.agents.load_agent_config` read ``config.yaml`` beside ``model.zip``,
and a run folder is named by the seed, not by a counter. Text files are written atomically.
"""

from __future__ import annotations

import csv
import importlib
import io
import json
import math
import platform
import re
import shutil
import subprocess
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from contour_env.learn.atomic import atomic_folder, replace_problem, write_atomic
from contour_env.learn.errors import UsageError
from contour_env.learn.hyperparams import REPO_ROOT

__all__ = [
    "PruningCheckpoint",
    "Run",
    "TrainingMonitor",
    "checkpoint_companions",
    "export_run",
    "git_state",
    "prune_buffers",
    "versions",
    "write_text_atomic",
]


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`contour_env.learn.atomic.write_atomic`)."""
    write_atomic(path, text)


def _schedule_text(x: Any) -> str | None:
    """rl-zoo's linear schedule as the ``lin_<value>`` it was read from (else None)."""
    try:
        from rl_zoo3.utils import SimpleLinearSchedule
    except ImportError:
        return None
    return f"lin_{x.initial_value:g}" if isinstance(x, SimpleLinearSchedule) else None


def _plain(x: Any) -> Any:
    """YAML-safe form of a configuration value (classes by name, arrays as lists)."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if x is None or isinstance(x, bool):
        return x
    for t in (str, int, float):  # plain types, not subclasses (torch's version string)
        if isinstance(x, t):
            return t(x)
    if isinstance(x, type):
        return f"{x.__module__}.{x.__qualname__}"
    if hasattr(x, "_sigma") and hasattr(x, "_mu"):  # SB3 action noise
        return {"type": type(x).__name__, "mean": _plain(x._mu), "sigma": _plain(x._sigma)}
    return _schedule_text(x) or repr(x)


# ====================================================================== provenance
def versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": platform.python_version()}
    mods = ("numpy", "torch", "stable_baselines3", "gymnasium", "sb3_contrib", "rl_zoo3", "numba")
    for mod in mods:
        try:
            out[mod] = str(importlib.import_module(mod).__version__)
        except Exception:  # noqa: BLE001 (optional packages)
            out[mod] = None
    import contour_env

    out["contour_env"] = contour_env.__version__
    return out


def git_state() -> dict[str, Any]:
    def git(*a):
        try:
            r = subprocess.run(
                ["git", *a], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10
            )
            return r.stdout.strip() if r.returncode == 0 else None
        except (OSError, subprocess.SubprocessError):
            return None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain") if commit else None
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


# ====================================================================== checkpoints
def prune_buffers(folder: Path, prefix: str = "model", keep: int = 1) -> None:
    """Delete all but the newest ``keep`` replay-buffer checkpoints in ``folder``."""
    pat = re.compile(rf"^{re.escape(prefix)}_replay_buffer_(\d+)_steps\.pkl$")
    found = sorted((int(m.group(1)), f) for f in folder.glob("*.pkl") if (m := pat.match(f.name)))
    for _, f in found[:-keep] if keep > 0 else found:
        f.unlink(missing_ok=True)


def checkpoint_companions(path: Path) -> tuple[Path | None, Path | None]:
    """The replay buffer and VecNormalize files saved with a model file, if they exist."""
    m = re.match(r"^(?P<prefix>.*)_(?P<n>\d+)_steps\.zip$", path.name)
    if m:
        pre, n = m.group("prefix"), m.group("n")
        buf = path.parent / f"{pre}_replay_buffer_{n}_steps.pkl"
        norm = path.parent / f"{pre}_vecnormalize_{n}_steps.pkl"
    else:
        buf = path.parent / "replay_buffer.pkl"
        norm = path.parent / "vecnormalize.pkl"
    return (buf if buf.exists() else None), (norm if norm.exists() else None)


class PruningCheckpoint(CheckpointCallback):
    """SB3's CheckpointCallback keeping only the newest replay buffer (they are large)."""

    def _on_step(self) -> bool:
        out = super()._on_step()
        if self.n_calls % self.save_freq == 0:
            prune_buffers(Path(self.save_path), self.name_prefix)
        return out


class TrainingMonitor(BaseCallback):
    """Periodic validation (best model, learning curve) and the wall-clock limit."""

    def __init__(self, run, eval_freq: int, deadline: float | None):
        super().__init__(verbose=0)
        self.run = run
        self.eval_freq = eval_freq
        self.deadline = deadline
        self.last_eval = None

    def _on_training_start(self) -> None:
        self.last_eval = self.num_timesteps

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.num_timesteps - self.last_eval >= self.eval_freq:
            self.last_eval = self.num_timesteps
            self.run.evaluate(self.model, logger=self.logger)
        if self.deadline is not None and time.time() > self.deadline:
            self.run.note("stopped at the --max-minutes limit")
            return False
        return True


# ====================================================================== the run
def selection_key(
    ev: Mapping[str, Any], select: str, harm_tol: float, chattering_tol: float | None
) -> tuple[int, float]:
    """The order in which ``select`` ranks one validation ``ev`` (smaller is better; see
    :class:`Run`): ``(0, score)`` for a model within the bounds (every model with ``"score"``,
    or one without the validator's ``harm``), else ``(1, its largest excess over them)``."""
    if select != "no-harm" or "harm" not in ev:
        return (0, ev["score"])
    excess = ev["harm"] - (1.0 + harm_tol)
    if chattering_tol is not None:
        excess = max(excess, ev["chattering"] - (1.0 + chattering_tol))
    if excess <= 0:
        return (0, ev["score"])
    return (1, excess)


class Run:
    """One training run (one seed): the folder, the validation and the learning curve.

    ``validator``: a :class:`contour_env.learn.validation.Validator` or None (this module does
    not import it, so that exporting a run needs no agent-loading code).

    ``select``: which validated model becomes ``best_model.zip``. ``"score"``: the lowest
    validation score. ``"no-harm"`` (the validator needs a ``base``): the lowest score among
    the models that are at most ``harm_tol`` worse than the base controller on every
    validation scenario (the leaderboard's do-no-harm rule, 5 %) and, when ``chattering_tol``
    is given, whose validation chattering is at most ``1 + chattering_tol`` times the base's
    (the validator's ``chattering``); while none is, the one that misses these bounds by the
    least (the largest relative excess over either).
    """

    def __init__(
        self,
        folder: Path,
        validator: Any,
        t0: float,
        select: str = "score",
        harm_tol: float = 0.05,
        chattering_tol: float | None = None,
    ):
        self.folder = folder
        self.validator = validator
        self.t0 = t0
        self.select = select
        self.harm_tol = float(harm_tol)
        self.chattering_tol = None if chattering_tol is None else float(chattering_tol)
        self.best = math.inf
        self.best_key: tuple[int, float] = (2, math.inf)
        self.best_step: int | None = None
        self.best_harm: float | None = None
        self.best_chattering: float | None = None
        self.curve: list[dict[str, Any]] = []
        self.evals: list[dict[str, Any]] = []
        self.notes: list[str] = []
        self.vecnorm = None

    def note(self, msg: str) -> None:
        self.notes.append(msg)
        print(f"[{self.folder.name}] {msg}", flush=True)

    def evaluate(self, model, logger=None) -> dict[str, Any] | None:
        buf = getattr(model, "ep_info_buffer", None) or []
        rew = float(np.mean([e["r"] for e in buf])) if buf else float("nan")
        length = float(np.mean([e["l"] for e in buf])) if buf else float("nan")
        row: dict[str, Any] = {
            "timesteps": int(model.num_timesteps),
            "wall_s": round(time.time() - self.t0, 2),
            "ep_rew_mean": rew,
            "ep_len_mean": length,
            "val_score": float("nan"),
            "val_contour_rms_mm": float("nan"),
            "best_val_score": self.best,
        }
        ev = None
        if self.validator is not None:
            ev = self._validate(model, row, logger)
        self.curve.append(row)
        self._write_curve()
        return ev

    def _validate(self, model, row: dict[str, Any], logger) -> dict[str, Any]:
        """Validate ``model`` into ``row``; save it as the best model if it is."""
        ev = self.validator.evaluate(model, self.vecnorm)
        ev["timesteps"] = int(model.num_timesteps)
        self.evals.append(ev)
        row["val_score"] = ev["score"]
        row["val_contour_rms_mm"] = ev["contour_rms_mean"] * 1e3
        key = self._key(ev)
        if key < self.best_key:
            self.best_key = key
            self.best, self.best_step = ev["score"], int(model.num_timesteps)
            self.best_harm = ev.get("harm")
            self.best_chattering = ev.get("chattering")
            model.save(self.folder / "best_model.zip")
            if self.vecnorm is not None:
                self.vecnorm.save(str(self.folder / "best_vecnormalize.pkl"))
        row["best_val_score"] = self.best
        if "harm" in ev:
            row["val_harm"] = ev["harm"]
            row["val_harm_scenario"] = ev["harm_scenario"]
        if "guard_harm" in ev:  # --guard-shapes: their worst alone (val_harm counts them too)
            row["val_guard_harm"] = ev["guard_harm"]
        if "chattering" in ev:
            row["val_chattering"] = ev["chattering"]
        if logger is not None:
            logger.record("eval/val_score", ev["score"])
            logger.record("eval/contour_rms_mm", row["val_contour_rms_mm"])
        print(
            f"[{self.folder.name}] {row['timesteps']} steps: validation score "
            f"{ev['score']:.4f} (contour RMS / CCCANTSMC, geometric mean over "
            f"{len(ev['scenarios'])} scenarios; best {self.best:.4f}), mean contour RMS "
            f"{row['val_contour_rms_mm']:.4f} mm, training episode reward {row['ep_rew_mean']:.1f}"
            + (
                f", worst scenario / base {ev['harm']:.3f} ({ev['harm_scenario']})"
                if "harm" in ev
                else ""
            )
            + (f", chattering / base {ev['chattering']:.3f}" if "chattering" in ev else "")
            + f" [{ev['eval_s']:.1f} s]",
            flush=True,
        )
        return ev

    def _key(self, ev: Mapping[str, Any]) -> tuple[int, float]:
        """The selection order of one evaluation (smaller is better; see the class doc)."""
        return selection_key(ev, self.select, self.harm_tol, self.chattering_tol)

    def _write_curve(self) -> None:
        text = io.StringIO(newline="")
        fields = list(dict.fromkeys(k for row in self.curve for k in row))
        w = csv.DictWriter(text, fieldnames=fields)
        w.writeheader()
        w.writerows(self.curve)
        write_text_atomic(self.folder / "learning_curve.csv", text.getvalue())
        write_text_atomic(self.folder / "evaluations.json", json.dumps(self.evals, indent=1))


def write_config(folder: Path, config: Mapping[str, Any]) -> None:
    """``folder/config.yaml`` from ``config`` (values made YAML-safe), atomically."""
    text = yaml.safe_dump(_plain(config), sort_keys=False, width=100)
    write_text_atomic(folder / "config.yaml", text)


# ====================================================================== export
def export_run(run_dir: str | Path, dest: str | Path, which: str = "best", force: bool = False):
    """Copy a run's best (or final) model as an agent folder the leaderboard ships.

    ``dest/model.zip``, ``dest/config.yaml`` (the run's, ``name`` set to ``dest``'s folder
    name, ``exported`` recording the source) and ``dest/vecnormalize.pkl`` if the run has one.
    The folder is written beside ``dest`` and renamed into place when complete, so a failed
    export leaves nothing behind (and an existing ``dest`` is replaced only with ``force``).
    """
    run, out = Path(run_dir), Path(dest)
    files = {"best": "best_model.zip", "final": "model.zip", "revalidated": "revalidated_model.zip"}
    if which not in files:
        raise UsageError(f"--export-model {which!r} is unknown; valid: {', '.join(files)}")
    src = run / files[which]
    if which == "revalidated" and not src.is_file():
        raise UsageError(
            f"--export-model revalidated: {str(run)!r} has no {src.name}; run python -m "
            f"contour_env.learn.revalidate {run} --write-model first"
        )
    cfg_file = run / "config.yaml"
    if not src.is_file() or not cfg_file.is_file():
        raise UsageError(f"--export: {str(run)!r} has no {src.name} and config.yaml")
    cfg = yaml.safe_load(cfg_file.read_text()) or {}
    if cfg.get("status") != "done":
        raise UsageError(
            f"--export: run {str(run)!r} did not finish (status {cfg.get('status')!r})"
        )
    if out.exists() and not force:
        raise UsageError(f"agent folder {str(out)!r} exists; pass --force to replace it")
    problem = replace_problem(out, ("config.yaml", "agent.yaml"), "an agent folder")
    if problem is not None:
        raise UsageError(f"agent folder {str(out)!r}: {problem}")
    with atomic_folder(out, replace=force) as tmp:
        shutil.copyfile(src, tmp / "model.zip")
        norm = run / ("best_vecnormalize.pkl" if which == "best" else "vecnormalize.pkl")
        if norm.is_file():
            shutil.copyfile(norm, tmp / "vecnormalize.pkl")
        best = cfg.get("best") or {}
        cfg["exported"] = {
            "from": str(run),
            "model": src.name,
            "timesteps": best.get("timesteps") if which == "best" else cfg.get("num_timesteps"),
            "val_score": best.get("val_score") if which == "best" else cfg.get("final_val_score"),
            "run_name": cfg.get("name"),
        }
        if which == "revalidated":
            cfg["exported"].update(_revalidated(run))
        cfg["name"] = out.name
        write_text_atomic(tmp / "config.yaml", yaml.safe_dump(cfg, sort_keys=False, width=100))
    return out


def _revalidated(run: Path) -> dict[str, Any]:
    """What an export of ``revalidated_model.zip`` records: the choice of the run's
    revalidation.json (``contour_env.learn.revalidate``), on its seeds."""
    try:
        doc = json.loads((run / "revalidation.json").read_text())
        choice = doc["choice"]
    except (OSError, ValueError, KeyError) as exc:
        raise UsageError(
            f"--export-model revalidated: {str(run)!r} has no readable revalidation.json ({exc})"
        ) from None
    out = {
        "timesteps": choice["timesteps"],
        "val_score": choice["score"],
        "revalidation": {
            "checkpoint": choice["model"],
            "seeds": doc["seeds"],
            "first_seed": doc["first_seed"],
            "command": doc.get("command"),
        },
    }
    guard = doc.get("guard")
    if guard:  # --guard-shapes: what the rule guarded, and the choice's worst there
        out["revalidation"]["guard"] = {
            **{k: guard[k] for k in ("shapes", "shape_seed", "seeds")},
            "worst": choice.get("guard_harm"),
            "worst_scenario": choice.get("guard_harm_scenario"),
        }
    return out
