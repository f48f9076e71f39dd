"""Named scenarios: the contour, the world, the sensors and actuators, the initial state.

A :class:`Scenario` is a frozen description. Everything random in it (mismatch, fault onset,
noise, ...) is drawn per episode from that episode's seed when a simulation is reset, so a
scenario plus a seed is one reproducible episode.

The ``paper`` scenario (Experiments section of the paper, with the gaps of NOTES.md filled):

* the triangle (0.3, 0.1) -> (0.1, 0.3) -> (0.1, 0.1) -> (0.3, 0.1) m, 1 s per edge, 3 s,
  control period 1 ms, q(0) = [0.3, 0.3] rad, dq(0) = 0, elbow q2 > 0;
* the experiment fault on joint 1 from Tf = 1.5 s (sigma: :data:`world.DEFAULT_SIGMA_PER_S`);
* the lumped uncertainty phi of eq. 3 (NOTES.md item 7), fixed so the scenario is
  deterministic: the true plant's masses and inertias are 10 % above the nominal model's,
  joint friction 0.5 N m s/rad viscous + 0.3 N m Coulomb, and an external disturbance torque
  2 sin(2 pi t) N m on each joint;
* a torque limit of 1000 N m per joint. The paper gives none, but without one the sliding-mode
  laws diverge in sampled data at 1 ms from q(0) = [0.3, 0.3]: the initial |s| is ~10-20 and
  the s|s| switching term needs T k |s| < 2 (k = upsilon = 165 on joint 2) to be stable. The
  limit binds in the first 24 ms and for a few ticks at the corners (t = 1 s and 2 s);
  docs/model.md reports how the results move with it.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from contour_env.model import yamltext
from contour_env.model.contours import (
    Circle,
    Contour,
    Lissajous,
    Polyline,
    check_reachable,
    paper_triangle,
)
from contour_env.model.contours.base import not_numeric
from contour_env.model.plant import DEFAULT_PARAMS, ArmParams, TwoLinkArm
from contour_env.model.world import (
    ActuatorSpec,
    FrictionSpec,
    PaperFaultSpec,
    SensorSpec,
    SinusoidDisturbanceSpec,
    UncertaintySpec,
    WorldSpec,
)
from contour_env.model.world.specs import _is_num

__all__ = [
    "Scenario",
    "SCENARIOS",
    "get_scenario",
    "register_scenario",
    "paper_scenario",
    "contour_from_dict",
    "contour_to_dict",
    "SPLITS",
    "SUITE_VERSION",
    "DEFAULT_SUITE_VERSION",
    "SUITES",
    "Suite",
    "get_suite",
    "load_suite",
    "scenarios_in_split",
]

#: Bounds on what a scenario file may ask for, checked before anything is allocated: ticks of
#: one episode (1e6: 1000 s at 1 kHz; the suite's episodes are seconds), RK4 substeps per
#: tick, seeds per scenario, and the file's size.
MAX_EPISODE_TICKS = 1_000_000
MAX_SUBSTEPS = 1000
MAX_SEEDS = 100_000
MAX_SUITE_BYTES = 5_000_000

_CONTOUR_KINDS = ("paper_triangle", "polyline", "circle", "lissajous")


def contour_from_dict(d: Mapping[str, Any]) -> Contour:
    """Build a contour from plain data; the dict is kept on the contour for ``contour_to_dict``.

    Kinds: ``{type: paper_triangle, corner_radius: 0}``; ``{type: polyline, vertices,
    durations | speed, corner_radius, closed}``; ``{type: circle, center, radius, period_s,
    duration_s, phase, direction}``; ``{type: lissajous, center, amplitude, freq, phase,
    duration_s}``. An optional ``time_scale`` > 0 stretches the timing law (0.5 = twice the
    feed rate) of a polyline or the paper triangle.
    """
    if not isinstance(d, Mapping) or "type" not in d:
        raise ValueError(f"contour must be a mapping with a 'type' key, got {d!r}")
    spec = copy.deepcopy(dict(d))
    kw = dict(spec)
    kind = kw.pop("type")
    if kind not in _CONTOUR_KINDS:
        raise ValueError(
            f"unknown contour type {kind!r}; expected one of {', '.join(_CONTOUR_KINDS)}"
        )
    scale = kw.pop("time_scale", 1.0)
    if not (_is_num(scale) and 0 < scale < float("inf")):  # not YAML's true, not 'fast'
        raise ValueError(f"contour time_scale must be a finite number > 0, got {scale!r}")
    scale = float(scale)
    try:
        if kind == "paper_triangle":
            c = paper_triangle(**kw)
            if scale != 1.0:
                c = Polyline(
                    c.vertices,
                    durations=np.asarray(c.durations) * scale,
                    corner_radius=c.corner_radius,
                    closed=True,
                    name="paper_triangle",
                )
        elif kind == "polyline":
            for key in ("durations", "speed"):  # scaled here: numbers only, as Polyline's
                if scale != 1.0 and kw.get(key) is not None and not_numeric(kw[key]):
                    raise ValueError(f"{key} must be numbers > 0, got {kw[key]!r}")
            if scale != 1.0 and kw.get("durations") is not None:
                kw["durations"] = np.asarray(kw["durations"], dtype=float) * scale
            elif scale != 1.0 and kw.get("speed") is not None:
                kw["speed"] = float(kw["speed"]) / scale
            c = Polyline(**kw)
        elif kind == "circle":
            c = Circle(**kw)
        else:
            c = Lissajous(**kw)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"contour {kind!r}: {exc}") from None
    c._spec = spec  # type: ignore[attr-defined]
    return c


def contour_to_dict(c: Contour) -> dict:
    spec = getattr(c, "_spec", None)
    if spec is None:
        raise ValueError(
            f"contour {c.name!r} was not built by contour_from_dict; it has no plain-data form"
        )
    return copy.deepcopy(spec)


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


#: A scenario name read from data: it names the leaderboard's files (``traces_<name>.png``).
_NAME = re.compile(r"[A-Za-z0-9_.+-]+")


@dataclass(frozen=True)
class Scenario:
    """One task: contour, world, sensors, actuators, initial state and timing.

    Attributes:
        name: registry name.
        contour: the reference path and timing law.
        params: the controllers' nominal model.
        uncertainty: mismatch between the nominal model and the true plant (per episode).
        world: friction, disturbance torques and faults.
        sensor, actuator: ideal by default.
        q0, dq0: initial joint state [rad, rad/s]; ``q0_spread_rad`` adds a uniform per-episode
            offset in [-spread, spread] to each joint.
        dt: control period [s]; ``substeps`` RK4 steps of the true plant per period.
        duration_s: episode length (default: the contour's duration).
        elbow: the inverse-kinematics branch of the reference (+1: q2 > 0).
        description: one line for tables.
    """

    name: str
    contour: Contour
    params: ArmParams = DEFAULT_PARAMS
    uncertainty: UncertaintySpec = field(default_factory=UncertaintySpec)
    world: WorldSpec = field(default_factory=WorldSpec)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    actuator: ActuatorSpec = field(default_factory=ActuatorSpec)
    q0: tuple[float, float] = (0.3, 0.3)
    dq0: tuple[float, float] = (0.0, 0.0)
    q0_spread_rad: float = 0.0
    dt: float = 1e-3
    substeps: int = 1
    duration_s: float | None = None
    elbow: int = 1
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.contour, Contour):
            raise ValueError(f"Scenario.contour must be a Contour, got {self.contour!r}")
        for name in ("q0", "dq0"):
            given = getattr(self, name)
            try:
                if not_numeric(given):  # [true, false] is no pair of angles
                    raise TypeError
                v = np.asarray(given, dtype=float)
            except (TypeError, ValueError):
                v = None
            if v is None or v.shape != (2,) or not np.all(np.isfinite(v)):
                shown = given if v is None or v.shape != (2,) else v.tolist()
                raise ValueError(f"Scenario.{name} must be two finite numbers, got {shown!r}")
            object.__setattr__(self, name, (float(v[0]), float(v[1])))
        for name in ("dt", "substeps", "duration_s", "q0_spread_rad", "elbow"):
            value = getattr(self, name)
            if not (_is_num(value) or (name == "duration_s" and value is None)):  # not YAML's true
                raise ValueError(f"Scenario.{name} must be a number, got {value!r}")
        if not (self.dt > 0 and np.isfinite(self.dt)):
            raise ValueError(f"Scenario.dt must be > 0, got {self.dt!r}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"Scenario.substeps must be an integer >= 1, got {self.substeps!r}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ValueError(f"Scenario.duration_s must be > 0, got {self.duration_s!r}")
        # Before anything is sized by it: an absurd horizon is refused, not allocated.
        if not self.horizon_s / self.dt <= MAX_EPISODE_TICKS:
            raise ValueError(
                f"scenario {self.name!r}: an episode of {self.horizon_s!r} s at dt {self.dt!r} s "
                f"is more than {MAX_EPISODE_TICKS} ticks"
            )
        if self.substeps > MAX_SUBSTEPS:
            raise ValueError(
                f"Scenario.substeps must be at most {MAX_SUBSTEPS}, got {self.substeps!r}"
            )
        if not self.q0_spread_rad >= 0:
            raise ValueError(f"Scenario.q0_spread_rad must be >= 0, got {self.q0_spread_rad!r}")
        if self.elbow not in (1, -1):
            raise ValueError(f"Scenario.elbow must be +1 or -1, got {self.elbow!r}")
        # A contour the arm cannot follow is rejected here, not mid-episode.
        try:
            check_reachable(TwoLinkArm(self.params), self.contour, elbow=self.elbow)
        except ValueError as exc:
            raise ValueError(f"scenario {self.name!r}: {exc}") from None

    @property
    def horizon_s(self) -> float:
        return self.contour.duration_s if self.duration_s is None else self.duration_s

    @property
    def n_ticks(self) -> int:
        """Number of control ticks of an episode (samples of the metrics, eq. 46)."""
        return int(round(self.horizon_s / self.dt))

    def replace(self, **changes) -> Scenario:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Every field as plain data (YAML/JSON); ``from_dict`` inverts it."""
        return _plain(
            {
                "name": self.name,
                "description": self.description,
                "contour": contour_to_dict(self.contour),
                "params": dataclasses.asdict(self.params),
                "uncertainty": self.uncertainty.to_dict(),
                "world": self.world.to_dict(),
                "sensor": self.sensor.to_dict(),
                "actuator": self.actuator.to_dict(),
                "q0": list(self.q0),
                "dq0": list(self.dq0),
                "q0_spread_rad": self.q0_spread_rad,
                "dt": self.dt,
                "substeps": self.substeps,
                "duration_s": self.duration_s,
                "elbow": self.elbow,
            }
        )

    @property
    def hash(self) -> str:
        """A stable hash of everything that defines the episodes (not name or description)."""
        d = self.to_dict()
        d.pop("name")
        d.pop("description")
        blob = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], name: str | None = None) -> Scenario:
        """Build a scenario from plain data (the form of ``to_dict`` or of a suite YAML entry).

        ``q0: reference`` starts the arm on the reference's first point (inverse kinematics
        with the scenario's elbow). Unknown keys raise ``ValueError`` naming them.
        """
        if not isinstance(d, Mapping):
            raise ValueError(f"a scenario must be a mapping of its fields, got {d!r}")
        d = dict(d)
        name = d.pop("name", name or "custom")
        if not isinstance(name, str):
            raise ValueError(
                f"scenario name must be a string, got {name!r} (letters, digits and _ . + -)"
            )
        if name in (".", "..") or not _NAME.fullmatch(name):
            raise ValueError(
                f"scenario name {name!r}: use letters, digits and _ . + - only (it names the "
                "leaderboard's files)"
            )
        d.pop("split", None)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(
                f"scenario {name!r}: unknown key {unknown[0]!r}; expected one of {sorted(known)}"
            )
        if "contour" not in d:
            raise ValueError(f"scenario {name!r}: missing key 'contour'")
        kw: dict[str, Any] = {"name": name}
        try:
            kw["contour"] = contour_from_dict(d.pop("contour"))
        except ValueError as exc:
            raise ValueError(f"scenario {name!r}: {exc}") from None
        if "params" in d:
            kw["params"] = _params_from_dict(name, d.pop("params"))
        spec_types = {
            "uncertainty": UncertaintySpec,
            "world": WorldSpec,
            "sensor": SensorSpec,
            "actuator": ActuatorSpec,
        }
        for key, typ in spec_types.items():
            if key in d:
                value = d.pop(key)
                if value is None:  # `world:` with nothing under it: the default
                    value = {}
                if not isinstance(value, Mapping):  # not `world: []` or `world: 0`
                    raise ValueError(
                        f"scenario {name!r}: {key} must be a mapping of "
                        f"{typ.__name__} fields, got {value!r}"
                    )
                kw[key] = typ.from_dict(value)
        for key in ("q0", "dq0"):
            if isinstance(d.get(key), str) and not (key == "q0" and d[key] == "reference"):
                want = "reference or two angles [rad]" if key == "q0" else "two speeds [rad/s]"
                raise ValueError(f"scenario {name!r}: {key} must be {want}, got {d[key]!r}")
            if key in d and not (key == "q0" and d[key] == "reference"):
                value = d.pop(key)  # checked in __post_init__ (`q0: 5` is no pair)
                kw[key] = tuple(value) if isinstance(value, list) else value
        kw.update({k: v for k, v in d.items() if k != "q0"})
        if d.get("q0") == "reference":
            arm = TwoLinkArm(kw.get("params", DEFAULT_PARAMS))
            p0 = kw["contour"].reference(0.0)[0]
            q0 = arm.inverse_kinematics(p0, elbow=kw.get("elbow", 1))
            kw["q0"] = (float(q0[0]), float(q0[1]))
        return cls(**kw)


def _params_from_dict(name: str, params: Any) -> ArmParams:
    """A scenario's ``params`` mapping as :class:`ArmParams`; ValueError naming the field."""
    known = [f.name for f in dataclasses.fields(ArmParams)]
    if not isinstance(params, Mapping):
        raise ValueError(
            f"scenario {name!r}: params must be a mapping of ArmParams fields {known}, "
            f"got {params!r}"
        )
    unknown = sorted(set(params) - set(known), key=str)
    if unknown:
        raise ValueError(
            f"scenario {name!r}: params: unknown field {unknown[0]!r}; expected one of {known}"
        )
    try:
        return ArmParams(**params)
    except ValueError as exc:
        raise ValueError(f"scenario {name!r}: {exc}") from None


def paper_scenario(faults: bool = True) -> Scenario:
    """The paper's experiment (see the module docstring); ``faults=False`` drops the fault."""
    world = WorldSpec(
        friction=FrictionSpec(viscous_nm_s=0.5, coulomb_nm=0.3),
        disturbances=(SinusoidDisturbanceSpec(amplitude_nm=2.0, frequency_hz=1.0),),
        faults=(PaperFaultSpec(),) if faults else (),
    )
    return Scenario(
        name="paper" if faults else "paper_nofault",
        contour=contour_from_dict({"type": "paper_triangle"}),
        uncertainty=UncertaintySpec(mass_scale=1.1, inertia_scale=1.1),
        world=world,
        actuator=ActuatorSpec(torque_limit_nm=1000.0),
        description="the paper's triangle, fault on joint 1 from 1.5 s"
        if faults
        else "the paper's triangle without the fault",
    )


SCENARIOS: dict[str, Scenario] = {}
#: The split of each scenario of the default suite: "train", "validation" or "test".
SPLITS: dict[str, str] = {}
SPLIT_NAMES = ("train", "validation", "test")
_DATA = Path(__file__).resolve().parents[1] / "data"
#: The suite files by version. v1 (``suite.yaml``) is kept byte for byte; v2 is the default.
SUITE_FILES: dict[int, Path] = {1: _DATA / "suite.yaml", 2: _DATA / "suite_v2.yaml"}
#: The version of the default suite (the leaderboard's, the env's and training's).
DEFAULT_SUITE_VERSION = 2
SUITE_PATH = SUITE_FILES[DEFAULT_SUITE_VERSION]
#: Seeds per scenario where a suite file names none (v1's leaderboard default).
DEFAULT_SEEDS = 10


def register_scenario(
    scenario: Scenario, overwrite: bool = False, split: str | None = None
) -> None:
    if scenario.name in SCENARIOS and not overwrite:
        raise ValueError(f"a scenario named {scenario.name!r} is already registered")
    if split is not None and split not in SPLIT_NAMES:
        raise ValueError(f"split must be one of {SPLIT_NAMES}, got {split!r}")
    SCENARIOS[scenario.name] = scenario
    if split is not None:
        SPLITS[scenario.name] = split


def get_scenario(name: str | Scenario, suite: int | str | None = None) -> Scenario:
    """A registered scenario by name; an unknown name lists the valid names and the nearest.

    Names are unique across the suite versions (v2's end in ``_v2``; ``paper`` and
    ``paper_nofault`` are the same scenario in both), so a name alone finds its scenario;
    ``suite`` (a version, see :func:`get_suite`) restricts the lookup to that suite.
    """
    if isinstance(name, Scenario):
        return name
    pool = SCENARIOS if suite is None else get_suite(suite).scenarios
    if name not in pool:
        near = difflib.get_close_matches(str(name), list(pool), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        where = "" if suite is None else f" in suite v{get_suite(suite).version}"
        raise ValueError(
            f"unknown scenario {name!r}{where}{hint}; valid names: {', '.join(sorted(pool))}"
        )
    return pool[name]


def scenarios_in_split(split: str, suite: int | str | None = None) -> list[str]:
    """Names of the scenarios in ``split`` ("train", "validation", "test" or "all") of the
    suite of version ``suite`` (None: the default suite, v2)."""
    splits = get_suite(suite).splits
    if split == "all":
        return list(splits)
    if split not in SPLIT_NAMES:
        raise ValueError(f"split must be one of {(*SPLIT_NAMES, 'all')}, got {split!r}")
    return [n for n, s in splits.items() if s == split]


def _merge(base: Any, over: Any) -> Any:
    if isinstance(base, Mapping) and isinstance(over, Mapping):
        out = {k: copy.deepcopy(v) for k, v in base.items()}
        for k, v in over.items():
            out[k] = _merge(base[k], v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(over)


def _hash_blob(d: Any) -> str:
    blob = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Suite:
    """A versioned set of scenarios with their splits, as read from a YAML file.

    ``seeds[name]`` is the number of seeds the scenario is scored with and
    ``deterministic[name]`` whether it has nothing random (scored once); ``frozen_hash`` is the
    hash the file declares (None if it declares none), :attr:`hash` the one its content gives.
    Where the file writes a seed protocol (a top-level ``seeds``, as v2 does, for all its
    scenarios; a scenario's own ``seeds`` or ``deterministic``, as a single-scenario file may,
    for that one), the scenario also carries it as the attributes ``n_seeds`` and
    ``deterministic`` (read by the leaderboard; not part of :attr:`Scenario.hash`, and not kept
    by ``Scenario.replace``). Where the file gives a ``frozen_hash``, :func:`load_suite` checks
    that it is :attr:`hash`.
    """

    version: int
    scenarios: dict
    splits: dict
    path: str
    seeds: dict = field(default_factory=dict)
    deterministic: dict = field(default_factory=dict)
    frozen_hash: str | None = None

    @property
    def hash(self) -> str:
        """A stable hash of what an agent may be trained and tuned on: the version and, per
        scenario, its :attr:`Scenario.hash`, split and deterministic flag (the same sha256 of
        sorted JSON as ``Scenario.hash``). Descriptions, comments and the seed counts (the
        scoring protocol, set by the interval rule once the suite's tuned baselines exist;
        the leaderboard records the seeds it used) do not count."""
        return _hash_blob(
            {
                "version": self.version,
                "scenarios": {
                    n: {
                        "hash": sc.hash,
                        "split": self.splits[n],
                        "deterministic": self.is_deterministic(n),
                    }
                    for n, sc in self.scenarios.items()
                },
            }
        )

    def seed_count(self, name: str) -> int:
        """Seeds the scenario is scored with (1 if it is deterministic)."""
        if self.is_deterministic(name):
            return 1
        return int(self.seeds.get(name, DEFAULT_SEEDS))

    def is_deterministic(self, name: str) -> bool:
        return bool(self.deterministic.get(name, False))

    def seeds_for(self, name: str, first_seed: int = 0, n: int | None = None) -> list[int]:
        """The seeds to score ``name`` with: ``n`` (default: the suite's count) from
        ``first_seed``, or only ``first_seed`` for a deterministic scenario."""
        if name not in self.scenarios:
            raise ValueError(f"suite v{self.version} has no scenario {name!r}")
        k = 1 if self.is_deterministic(name) else (self.seed_count(name) if n is None else n)
        return list(range(int(first_seed), int(first_seed) + int(k)))


def _seed_count(where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_SEEDS:
        raise ValueError(f"{where}: seeds must be an integer in 1..{MAX_SEEDS}, got {value!r}")
    return int(value)


#: The top-level keys of a suite file (see :func:`load_suite`).
_SUITE_KEYS = ("version", "frozen_hash", "seeds", "defaults", "scenarios")
#: The keys of a suite entry (or of a single-scenario file) that are not Scenario fields.
_ENTRY_KEYS = ("split", "seeds", "deterministic", "inherit_defaults")


def _read_suite_doc(path: Path) -> dict:
    """A scenario file's mapping, a single-scenario file wrapped as a one-scenario suite;
    ValueError (one line naming the file) if it is missing, too big, not UTF-8, not YAML (a key
    given twice included) or no mapping. Numbers such as ``1e-3`` are floats
    (:mod:`contour_env.model.yamltext`)."""
    import yaml

    where = f"scenario file {str(path)!r}"
    try:
        if path.is_dir():
            raise ValueError(f"{where} is a directory, not a file")
        size = path.stat().st_size
        if size > MAX_SUITE_BYTES:
            raise ValueError(f"{where}: {size} bytes, at most {MAX_SUITE_BYTES}")
        doc = yamltext.load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{where} does not exist") from None
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{where} is not UTF-8 text: byte {exc.object[exc.start]:#04x} at offset {exc.start}"
        ) from None
    except OSError as exc:
        raise ValueError(f"{where} cannot be read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        # PyYAML's message spans lines; one line names the problem and where it is. A tag
        # that would construct an object (!!python/object) is refused by safe_load here.
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ValueError(f"{where} is not valid YAML: {problem}{at}") from None
    if not isinstance(doc, Mapping):
        raise ValueError(f"{where}: expected a mapping at the top level")
    if "scenarios" not in doc:
        doc = dict(doc)
        version = doc.pop("version", 0)
        name = doc.get("name", path.stem)
        if not isinstance(name, str):
            raise ValueError(
                f"{where}: name must be a string (letters, digits and _ . + -), got {name!r}"
            )
        return {"version": version, "scenarios": {name: doc}}
    unknown = sorted(set(doc) - set(_SUITE_KEYS), key=str)
    if unknown:
        hint = difflib.get_close_matches(str(unknown[0]), _SUITE_KEYS, n=1)
        near = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise ValueError(
            f"{where}: unknown top-level key {unknown[0]!r}{near}; a suite file has "
            f"{', '.join(_SUITE_KEYS)}"
        )
    return dict(doc)


def _suite_entry(
    where_file: str, name: Any, entry: Any, defaults: Mapping, default_seeds: int
) -> tuple[Scenario, str, int, bool, bool]:
    """One scenario of a suite file: ``(scenario, split, seed count, deterministic, whether the
    entry writes its seeds or deterministic flag)``."""
    if not isinstance(name, str):
        raise ValueError(
            f"{where_file}: scenario names must be strings (letters, digits and _ . + -), "
            f"got {name!r}"
        )
    where = f"{where_file}, scenario {name!r}"
    if not isinstance(entry, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {entry!r}")
    entry = dict(entry)
    known = sorted({f.name for f in dataclasses.fields(Scenario)} | set(_ENTRY_KEYS))
    unknown = sorted(set(entry) - set(known), key=str)
    if unknown:
        raise ValueError(f"{where}: unknown key {unknown[0]!r}; expected one of {known}")
    if "name" in entry:
        given = entry.pop("name")
        if given != name:
            raise ValueError(
                f"{where}: name {given!r} differs from the scenario's key {name!r}; the key "
                "names a suite's scenario (drop the name, or make them equal)"
            )
    written = "seeds" in entry or "deterministic" in entry
    split = entry.pop("split", "test")
    if split not in SPLIT_NAMES:
        raise ValueError(f"{where}: split must be one of {SPLIT_NAMES}, got {split!r}")
    det = entry.pop("deterministic", False)
    if not isinstance(det, bool):
        raise ValueError(f"{where}: deterministic must be true or false, got {det!r}")
    if "seeds" in entry:
        n_seeds = _seed_count(where, entry.pop("seeds"))
        if det:
            raise ValueError(
                f"{where}: a deterministic scenario is scored once; give no seeds, got {n_seeds!r}"
            )
    else:
        n_seeds = default_seeds
    inherit = entry.pop("inherit_defaults", True)
    if not isinstance(inherit, bool):
        raise ValueError(f"{where}: inherit_defaults must be true or false, got {inherit!r}")
    if inherit:
        entry = _merge(defaults, entry)
    try:
        scenario = Scenario.from_dict(entry, name=name)
    except ValueError as exc:
        raise ValueError(f"{where_file}: {exc}") from None
    return scenario, split, (1 if det else n_seeds), det, written


def _suite_version(where_file: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"{where_file}: version must be an integer >= 0, got {value!r}")
    return int(value)


def load_suite(path: str | Path | None = None) -> Suite:
    """Read a suite file (the format of ``data/suite_v2.yaml``) or a single-scenario file.

    A suite file has the top-level keys ``version``, ``frozen_hash``, ``seeds``, ``defaults``
    and ``scenarios`` (any other is refused). A single-scenario file is one
    ``Scenario.from_dict`` mapping with a ``name`` and, as a suite's entry may, a ``split``
    (default "test"), ``seeds`` and ``deterministic``. A suite may give ``seeds`` (top level:
    the default count; per scenario: its own) and, per scenario, ``deterministic: true``; a
    scenario whose seeds or flag the file writes carries them as ``n_seeds`` and
    ``deterministic`` (see :class:`Suite`). Where the file gives a ``frozen_hash``, it must be
    the :attr:`Suite.hash` of what the file defines. A key given twice is refused. Errors are
    one line naming the file (and the scenario). ``path`` None reads the default suite's file.
    """
    path = Path(SUITE_PATH if path is None else path)
    doc = _read_suite_doc(path)
    where_file = f"scenario file {str(path)!r}"
    version = _suite_version(where_file, doc.get("version", 0))
    defaults = doc.get("defaults", {})
    if defaults is None:
        defaults = {}
    if not isinstance(defaults, dict):
        raise ValueError(f"{where_file}: defaults must be a mapping, got {defaults!r}")
    fields_ = sorted(f.name for f in dataclasses.fields(Scenario) if f.name != "name")
    odd = sorted(set(defaults) - set(fields_), key=str)
    if odd:
        raise ValueError(
            f"{where_file}: defaults: unknown key {odd[0]!r}; expected one of {fields_} "
            f"({', '.join(_ENTRY_KEYS)} and name go in each scenario)"
        )
    entries = doc["scenarios"]
    if not isinstance(entries, dict) or not entries:
        raise ValueError(
            f"{where_file}: scenarios must be a non-empty mapping of name -> scenario, "
            f"got {entries!r}"
        )
    default_seeds = _seed_count(where_file, doc.get("seeds", DEFAULT_SEEDS))
    frozen = doc.get("frozen_hash")
    if frozen is not None and not isinstance(frozen, str):
        raise ValueError(
            f"{where_file}: frozen_hash must be a string (write it in quotes), got {frozen!r}"
        )
    scenarios, splits, seeds, deterministic, written = {}, {}, {}, {}, {}
    for name, entry in entries.items():
        sc, split, n_seeds, det, wrote = _suite_entry(
            where_file, name, entry, defaults, default_seeds
        )
        scenarios[name] = sc
        splits[name] = split
        seeds[name] = n_seeds
        deterministic[name] = det
        written[name] = wrote
    # The seed protocol the file writes (the top-level seeds for all, an entry's own seeds or
    # flag for it, as in a single-scenario file) travels on the scenario, for the leaderboard.
    for name, sc in scenarios.items():
        if "seeds" in doc or written[name]:
            object.__setattr__(sc, "n_seeds", seeds[name])
            object.__setattr__(sc, "deterministic", deterministic[name])
    suite = Suite(version, scenarios, splits, str(path), seeds, deterministic, frozen)
    if frozen is not None and suite.hash != frozen:
        raise ValueError(
            f"{where_file}: frozen_hash {frozen!r} is not the hash of the suite it defines "
            f"({suite.hash!r}); a frozen suite is not edited in place: bump its version and "
            "write the new hash"
        )
    return suite


#: The loaded suites by version.
SUITES: dict[int, Suite] = {v: load_suite(p) for v, p in SUITE_FILES.items()}


def get_suite(version: int | str | None = None) -> Suite:
    """The suite of ``version``: 1, 2, "1", "2", "v1", "v2" (None: the default, v2)."""
    if version is None:
        return SUITES[DEFAULT_SUITE_VERSION]
    key = version
    if isinstance(key, str):
        key = key.strip().lower().removeprefix("v")
        key = int(key) if key.isdigit() else key
    if isinstance(key, bool) or key not in SUITES:
        valid = ", ".join(f"v{v}" for v in sorted(SUITES))
        raise ValueError(f"unknown suite version {version!r}; valid: {valid}")
    return SUITES[key]


SUITE = get_suite()
SUITE_VERSION = SUITE.version
# The default suite first, so a name shared by two versions (one scenario, same hash) finds the
# default suite's object, with its seed protocol.
for _suite in sorted(SUITES.values(), key=lambda s: s.version != DEFAULT_SUITE_VERSION):
    for _name, _sc in _suite.scenarios.items():
        if _name in SCENARIOS:
            if SCENARIOS[_name].hash != _sc.hash:
                raise ValueError(
                    f"scenario {_name!r} differs between suite files; a name must mean one "
                    "scenario in every version"
                )
            continue
        register_scenario(_sc)
SPLITS.update(SUITE.splits)
