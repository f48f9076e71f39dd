"""The transfer probe (contour_env.bench.transfer): its contours are what their names say, an
agent that adds nothing ties its base exactly, and bad input gets one clear line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from contour_env.bench import transfer
from contour_env.learn.agents import ControllerPolicy, named_controllers, run_agent
from contour_env.model.scenarios import get_scenario


class _Constant:
    """A residual policy that always outputs ``action``, on the v2 tuned base."""

    def __init__(self, action, **env_kwargs):
        ctrl, params = named_controllers(2)["CCCANTSMC-tuned"]
        self.action = np.asarray(action, dtype=float)
        self.env_kwargs = {
            "action_mode": "residual",
            "controller": ctrl,
            "controller_kwargs": params,
            **env_kwargs,
        }

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.tile(self.action, (len(obs), 1)), None


def _vertices(sc) -> np.ndarray:
    return np.asarray(sc.to_dict()["contour"]["vertices"], dtype=float)[:-1]


def _corner_deg(v: np.ndarray, i: int) -> float:
    a, b = v[i - 1] - v[i], v[(i + 1) % len(v)] - v[i]
    return math.degrees(math.acos(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b)))


def test_probe_contours_are_what_their_names_say():
    probes = {p: sc for _, p, sc in transfer.probe_scenarios()}
    assert len(probes) == len(transfer.PROBES)
    assert probes["as in the world"] is get_scenario("tri_nominal_v2")
    paper = np.array([[0.3, 0.1], [0.1, 0.3], [0.1, 0.1]])
    second = _vertices(probes["started at its second corner"])
    np.testing.assert_allclose(second[0], paper[1])
    assert sorted(map(tuple, second)) == sorted(map(tuple, paper))  # the same corners
    cw = _vertices(probes["clockwise"])
    # Clockwise: the signed area (shoelace) flips sign against the paper's counter-clockwise.
    area = lambda v: 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])  # noqa: E731
    assert area(paper) > 0 > area(cw)
    for deg in (25, 35, 55):
        v = _vertices(probes[f"hypotenuse corners {deg} deg"])
        assert _corner_deg(v, 0) == pytest.approx(deg, abs=1e-6)
        assert _corner_deg(v, 1) == pytest.approx(deg, abs=1e-6)
    star = _vertices(probes["five-pointed star, R 10 / 2.5 cm"])
    assert len(star) == 10 and _corner_deg(star, 0) < 40  # a sharp tip (36 deg)
    # The world is the world's: the same drive chain and faults on every probe.
    world = get_scenario("tri_nominal_v2")
    for sc in probes.values():
        assert sc.actuator == world.actuator and sc.sensor == world.sensor


def test_an_agent_that_adds_nothing_ties_its_base_exactly(monkeypatch):
    monkeypatch.setattr(transfer, "PROBES", transfer.PROBES[:2] + transfer.PROBES[-1:])
    rows = transfer.transfer_rows(_Constant([0.0, 0.0]), n_seeds=2, duration_s=0.4)
    assert [r["probe"] for r in rows] == [
        "as in the world",
        "constant speed",
        "three-pointed star, R 10 / 3 cm",
    ]
    for r in rows:
        assert r["ratio"] == 1.0 and r["lo"] == 1.0 and r["hi"] == 1.0
        assert r["agent_contour_rms_m"] == r["base_contour_rms_m"] > 0


def test_the_base_is_the_agents_own_law(monkeypatch):
    """The base is the agent env's controller and gains (the v2 tuned ones here), run as a
    classical law; a residual that pushes away from the contour is worse than it."""
    monkeypatch.setattr(transfer, "PROBES", transfer.PROBES[:1])
    agent = _Constant([0.8, -0.8], residual_fraction=0.5)
    (row,) = transfer.transfer_rows(agent, n_seeds=2, first_seed=7, duration_s=0.4)
    sc = get_scenario("tri_nominal_v2").replace(duration_s=0.4)
    ctrl, params = named_controllers(2)["CCCANTSMC-tuned"]
    base, _ = run_agent(ControllerPolicy(ctrl, **params), sc, [7, 8])
    assert row["base_contour_rms_m"] == pytest.approx(
        np.mean(base.metrics["contour_rms"]), rel=1e-12
    )
    assert row["ratio"] > 1.5 and row["lo"] > 1.0


def test_bad_input_gets_one_clear_line(tmp_path, capsys):
    with pytest.raises(ValueError, match="'tri_fast_v2' is a test-split scenario"):
        transfer.probe_scenarios("tri_fast_v2")
    with pytest.raises(ValueError, match=r"^--world: unknown scenario 'tri_nominl_v2'"):
        transfer.probe_scenarios("tri_nominl_v2")
    with pytest.raises(ValueError, match="action_mode 'gains'"):
        transfer.transfer_rows(_Constant([0.0] * 5, action_mode="gains"))
    with pytest.raises(ValueError, match="--seeds must be an integer >= 2"):
        transfer.transfer_rows(_Constant([0.0, 0.0]), n_seeds=1)
    out = tmp_path / "t.json"
    out.write_text("{}")
    rc = transfer.main(["--agent", "agents/v2/ppo_history_smooth_v2", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "exists; give --force" in err[0]
    assert json.loads(out.read_text()) == {}  # nothing overwritten
    rc = transfer.main(["--agent", "agents/v2/ppo_history_smooth_v2", "--first-seed", "-1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == ["error: --first-seed must be a non-negative integer, got -1"]


@pytest.mark.parametrize(
    ("agent", "world", "line"),
    [
        ("agents/ppo_residual", "tri_nominal_v2", "error: agent 'agents/ppo_residual': trained "
         "on suite v1 (its config.yaml records suite version 1); --world 'tri_nominal_v2' is a "
         "scenario of suite v2: give a world of suite v1 (e.g. --world tri_nominal)"),
        ("agents/v2/ppo_history_smooth_v2", "tri_nominal", "error: agent "
         "'agents/v2/ppo_history_smooth_v2': trained on suite v2 (its agent.yaml records suite "
         "version 2); --world 'tri_nominal' is a scenario of suite v1: give a world of suite v2 "
         "(e.g. --world tri_nominal_v2)"),
    ],
)  # fmt: skip
def test_an_agent_of_another_suite_than_the_world_is_one_line(
    agent, world, line, monkeypatch, capsys
):
    """A v1 agent was probed on the default v2 world without a word (the leaderboard refuses
    it on v2): its drive chain and sensing are none the agent was trained on."""
    from contour_env.learn.agents import REPO_ROOT

    monkeypatch.chdir(REPO_ROOT)
    monkeypatch.setattr(transfer, "transfer_rows", lambda *a, **k: pytest.fail("it ran"))
    rc = transfer.main(["--agent", agent, "--world", world, "--seeds", "2"])
    assert rc == 2 and capsys.readouterr().err.strip().splitlines() == [line]
    with pytest.raises(ValueError, match="trained on suite v"):
        transfer._check_suite(agent, world)


def test_every_agent_is_checked_before_the_first_one_runs(monkeypatch, capsys, tmp_path):
    """A missing (or gains-mode) second --agent was found only after the first agent's probes
    had run and printed their table."""
    from contour_env.learn.agents import REPO_ROOT

    monkeypatch.chdir(REPO_ROOT)
    monkeypatch.setattr(transfer, "transfer_rows", lambda *a, **k: pytest.fail("it ran"))
    good = "agents/v2/ppo_history_smooth_v2"
    for second, msg in [
        (str(tmp_path / "nope"), f"error: agent file '{tmp_path / 'nope'}' does not exist"),
        ("agents/v2/ppo_gains_tuned_v2", "error: agent 'agents/v2/ppo_gains_tuned_v2': "
         "action_mode 'gains'; the probe compares a residual agent with its base"),
    ]:  # fmt: skip
        rc = transfer.main(["--agent", good, "--agent", second, "--seeds", "2"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and err[0].startswith(msg)
    rc = transfer.main(["--agent", good, "--seeds", "1"])
    assert capsys.readouterr().err.strip() == (
        "error: --seeds must be an integer >= 2 (a paired interval), got 1"
    )
