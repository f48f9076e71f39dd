"""The shipped suite-v2 agents (agents/v2/<name>/) and the leaderboard's agent discovery:
each agent is scored on the suite its agent.yaml records, v1's agents (no record) on v1."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from contour_env.bench.leaderboard import agent_suite_version, shipped_agents
from contour_env.learn.agents import run_agent
from contour_env.model.scenarios import Scenario, get_scenario, get_suite, scenarios_in_split

ROOT = Path(__file__).resolve().parents[1]
V1_AGENTS = sorted((ROOT / "agents").glob("*/agent.yaml"))
V2_AGENTS = sorted((ROOT / "agents" / "v2").glob("*/agent.yaml"))


def test_agent_suite_version_reads_the_record_and_defaults_to_v1(tmp_path):
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump({"name": "x", "env_kwargs": {}}))
    new = tmp_path / "new.yaml"
    new.write_text(yaml.safe_dump({"name": "y", "suite": {"version": 2, "hash": "h"}}))
    assert agent_suite_version(old) == 1  # from before the record: trained on v1
    assert agent_suite_version(new) == 2
    assert agent_suite_version(tmp_path / "missing.yaml") == 1


def test_each_suite_scores_its_own_shipped_agents():
    v1 = [Path(m.path) for m in shipped_agents("v1")]
    v2 = [Path(m.path) for m in shipped_agents("v2")]
    assert v1 == V1_AGENTS  # the v1 agents stay scorable with --suite v1
    assert v2 == V2_AGENTS and [Path(m.path) for m in shipped_agents()] == v2  # v2: default
    assert not set(v1) & set(v2)


@pytest.mark.parametrize("spec", V2_AGENTS, ids=lambda p: p.parent.name)
def test_shipped_v2_agent_records_its_suite_and_runs(spec):
    doc = yaml.safe_load(spec.read_text())
    suite = get_suite(2)
    assert doc["name"] == spec.parent.name and doc["name"].endswith("_v2")
    rec = doc["suite"]
    assert rec["version"] == 2 and rec["hash"] == suite.hash
    assert rec["scenario_hashes"] == {n: sc.hash for n, sc in suite.scenarios.items()}
    run = yaml.safe_load((spec.parent / "config.yaml").read_text())  # the run's record
    assert run["status"] == "done" and run["suite"] == rec and run["name"] == doc["name"]
    assert run["env_kwargs"] == doc["env_kwargs"]
    train = set(scenarios_in_split("train", suite=2))
    names = [s["name"] for s in run["train_scenarios"]]
    shapes = {
        d["name"]: Scenario.from_dict(d) for d in (run.get("shapes") or {}).get("scenarios", [])
    }
    assert names and set(names) - set(shapes) <= train  # never test
    for entry in run["train_scenarios"]:  # a generated shape: a train scenario's world, recorded
        if entry["name"] in shapes:
            base = entry["name"].rsplit("_shape", 1)[0]
            assert base in train and shapes[entry["name"]].hash == entry["hash"]
    assert {s["name"] for s in run["validation_scenarios"]} <= set(
        scenarios_in_split("validation", suite=2)
    )
    assert 0 < run["wall_time_s"] <= 30 * 60  # the budget of issue 17, recorded by train.py
    for f in spec.parent.iterdir():  # small enough to commit, data only
        assert f.suffix in (".yaml", ".safetensors") and f.stat().st_size < 500_000, f
    sc = get_scenario("tri_slow_drive_v2").replace(name="short", duration_s=0.1)
    res = run_agent(str(spec.parent), sc, [0, 1])
    assert np.all(np.isfinite(res.metrics["contour_rms"]))
