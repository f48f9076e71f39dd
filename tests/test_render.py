"""The renderer (contour_env.envs.render) and the leaderboard's trace figures
(contour_env.bench.plots): bad sizes are one line, and a trace shows its own scenario's split
and contour on either suite, or for a scenario file's scenario."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import contour_env  # noqa: F401  (registers ContourTracking-v0)
from contour_env.bench import paper, plots
from contour_env.control.laws import make_controller
from contour_env.engine import simulate
from contour_env.envs.render import ArmRenderer
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import get_scenario


@pytest.mark.parametrize("size", [0, 31, 4097, -3, 2.5, 64.0, True, "64", None])
def test_the_renderer_refuses_a_bad_size_in_one_line(size):
    """``ArmRenderer(size=0)`` drew empty (0, 0, 3) frames and 2.5 was cut to 2 silently."""
    sc = get_scenario("paper")
    with pytest.raises(ValueError) as exc:
        ArmRenderer(sc.params, sc.contour, np.zeros((10, 2)), size=size)
    assert str(exc.value) == f"size must be an integer in [32, 4096] px, got {size!r}"


@pytest.mark.parametrize("mode", ["torque", "residual", "gains"])
def test_frames_are_square_uint8_in_every_action_mode(mode):
    env = gym.make("ContourTracking-v0", render_mode="rgb_array", render_size=48,
                   action_mode=mode, agent_period=10)  # fmt: skip
    assert env.metadata["render_fps"] == 100  # one frame per agent step of 10 ms
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    frame = env.render()
    assert frame.shape == (48, 48, 3) and frame.dtype == np.uint8
    assert ArmRenderer(env.unwrapped.scenario.params, env.unwrapped.scenario.contour,
                       np.zeros((4, 2)), size=np.int64(48)).size == 48  # fmt: skip


def _trace_figure(monkeypatch, tmp_path, name, split, sc):
    """The trace figure ``plot_all`` draws for scenario ``name`` (one PID episode of ``sc``)
    when the run's summary gives it ``split``."""
    res = simulate(sc.replace(duration_s=0.2), make_controller("PID", TwoLinkArm(sc.params)),
                   seeds=[0], record=True)  # fmt: skip
    trajs = {"PID": {name: res.trajectories}}
    summary = {"per_scenario": [{"method": "PID", "scenario": name, "split": split}]}
    figs = {}
    monkeypatch.setattr(plots, "_bar", lambda *a: ("bar", ""))
    monkeypatch.setattr(plots, "_pareto", lambda *a: ("pareto", ""))
    monkeypatch.setattr(paper, "_save_atomic", lambda fig, path: figs.update({path.name: fig}))
    plots.plot_all(summary, {}, trajs, tmp_path, None)
    fig = figs[f"traces_{name}.png"]
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    return fig._suptitle.get_text(), lines


def test_a_v1_scenarios_trace_shows_its_split_and_contour(monkeypatch, tmp_path):
    """``--suite v1``'s traces were titled "(custom split)" and drew no contour: the split and
    the contour were looked up in the default suite (v2) only."""
    title, lines = _trace_figure(
        monkeypatch, tmp_path, "tri_nominal", "train", get_scenario("tri_nominal", suite=1)
    )
    assert title.startswith("tri_nominal (train split)")
    assert "contour" in lines and len(lines["contour"].get_xdata()) == 1500


def test_a_scenario_files_trace_draws_the_reference_it_tracked(monkeypatch, tmp_path):
    sc = get_scenario("circle_nominal_v2")
    title, lines = _trace_figure(monkeypatch, tmp_path, "my_circle", "custom", sc)
    assert title.startswith("my_circle (custom split)")
    x = lines["contour"].get_xdata()  # the reference p_d of the episode (0.2 s at 1 ms)
    pd = sc.replace(duration_s=0.2).contour
    assert len(x) == 200 and np.isclose(x[0], pd.reference(0.0)[0][0])


def _vs_base_figure(monkeypatch, tmp_path, rows):
    figs = {}
    monkeypatch.setattr(plots, "_bar", lambda *a: ("bar", ""))
    monkeypatch.setattr(plots, "_pareto", lambda *a: ("pareto", ""))
    monkeypatch.setattr(paper, "_save_atomic", lambda fig, path: figs.update({path.name: fig}))
    written = plots.plot_all({"per_scenario": rows}, {}, {}, tmp_path, None)
    return figs.get("vs_base.png"), [name for name, _ in written]


def test_the_vs_base_figure_draws_each_agent_over_its_base_per_scenario(monkeypatch, tmp_path):
    """``vs_base.png``: one point per (agent, scenario) at its ratio to the base, with the
    paired interval as an error bar, one panel per split in the suite's order; none is drawn
    when no agent was scored."""
    rows = [
        {"method": "PID", "scenario": "a", "split": "test", "vs_base": None},
        {"method": "ag1", "scenario": "a", "split": "test", "vs_base": 0.8, "vs_base_lo": 0.7,
         "vs_base_hi": 0.9},
        {"method": "ag1", "scenario": "b", "split": "train", "vs_base": 1.2, "vs_base_lo": 1.1,
         "vs_base_hi": 1.3},
        {"method": "ag2", "scenario": "a", "split": "test", "vs_base": 1.01, "vs_base_lo": None,
         "vs_base_hi": None, "deterministic": True},
    ]  # fmt: skip
    fig, names = _vs_base_figure(monkeypatch, tmp_path, rows)
    assert "vs_base.png" in names
    train, test = fig.axes[:2]
    assert [t.get_text() for t in train.get_yticklabels()] == ["b"]
    assert train.get_title() == "train split (1 scenario)"
    assert test.get_title() == "test split (1 scenario)"
    points = {}
    for line in test.get_lines():
        x = line.get_xdata()
        if len(x) == 1 and line.get_marker() in ("o", "D"):
            points[line.get_marker()] = float(x[0])
    assert points == {"o": 0.8, "D": 1.01}  # ag1's point, ag2's deterministic one
    bars = [c for c in test.collections if len(c.get_segments())]
    (seg,) = bars[0].get_segments()
    assert seg[:, 0].tolist() == pytest.approx([0.7, 0.9])  # ag1's interval on test
    vlines = sorted(float(ln.get_xdata()[0]) for ln in test.get_lines() if len(ln.get_xdata()) == 2)
    assert vlines == [1.0, plots.HARM_RATIO]
    fig, names = _vs_base_figure(monkeypatch, tmp_path, rows[:1])
    assert fig is None and "vs_base.png" not in names


def test_the_vs_base_figure_marks_a_diverged_ratio_at_its_right_edge(monkeypatch, tmp_path):
    """A ratio of inf or nan (a diverged episode) was dropped from the figure without a trace,
    and an agent whose first point was missing got no legend entry."""
    rows = [
        {"method": "ag1", "scenario": "a", "split": "test", "vs_base": 0.9, "vs_base_lo": 0.8,
         "vs_base_hi": 1.0},
        {"method": "ag2", "scenario": "b", "split": "test", "vs_base": float("inf"),
         "vs_base_lo": float("nan"), "vs_base_hi": float("inf")},
    ]  # fmt: skip
    fig, _ = _vs_base_figure(monkeypatch, tmp_path, rows)
    (ax,) = fig.axes
    right = ax.get_xlim()[1]
    edge = [ln for ln in ax.get_lines() if ln.get_marker() == ">"]
    assert len(edge) == 1 and float(edge[0].get_xdata()[0]) == right
    assert [t.get_text() for t in ax.texts] == ["inf"]
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["ag1", "ag2"]


def test_the_headline_plots_say_a_diverged_methods_ratio_instead_of_dropping_it(tmp_path):
    """A method whose geometric mean is inf (a diverged episode) drew no bar and no point,
    with matplotlib's "invalid value" warnings: its value is written now."""
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}

    def save(fig, path):
        figs[path.name] = fig

    agg = [
        {"method": m, "group": g, "n_scenarios": 1, "reference": "CCCANTSMC", "rel_contour": v,
         "rel_contour_lo": v, "rel_contour_hi": v, "rel_chattering": v,
         "rel_chattering_lo": v, "rel_chattering_hi": v}
        for m, v in (("CCCANTSMC", 1.0), ("bad", float("inf")), ("PID", 0.5))
        for g in ("all", "test")
    ]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        plots._bar(plt, {"aggregate": agg}, tmp_path, save)
        plots._pareto(plt, {"aggregate": agg}, tmp_path, save)
    (bar,) = figs["bar_contour_rms.png"].axes
    assert [t.get_text() for t in bar.texts] == ["inf", "inf"]  # one per split, at "bad"
    names = [t.get_text() for t in bar.get_xticklabels()]
    assert [round(t.get_position()[0]) for t in bar.texts] == [names.index("bad")] * 2
    legend = figs["pareto_contour_vs_chattering.png"].axes[0].get_legend()
    assert "bad (diverged: contour inf, chattering inf; not drawn)" in [
        t.get_text() for t in legend.get_texts()
    ]
