"""The map the PNGs draw (sim/draw.py), eval --png's episode grid and its episodes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar  # noqa: E402

from uavbridge.cli import main  # noqa: E402
from uavbridge.mission import load_mission  # noqa: E402
from uavbridge.sim.draw import Scene, Track, draw_scene, mark_interval, nice_length  # noqa: E402
from uavbridge.sim.episode_grid import sample_episodes  # noqa: E402
from uavbridge.sim.rollout import apf_policy, evaluate  # noqa: E402


@pytest.mark.parametrize("span,want", [(500, 100), (600, 200), (2000, 500), (37, 10), (4, 1)])
def test_nice_lengths(span, want):
    assert nice_length(span) == want


def test_marks_every_round_step():
    assert mark_interval(31.5) == 10 and mark_interval(200) == 50


def test_scene_in_metres_with_legend_scale_bar_and_time_marks():
    t = np.arange(41) * 0.5                       # 20 s
    xy = np.stack([np.linspace(-0.5, 0.5, 41), np.zeros(41)], 1)
    sc = Scene(bounds=(-1, 1, -1, 1), metres_per_unit=250.0,
               uavs=[Track(xy, t), Track(xy + [0, 0.2], t)], targets=[Track(xy[:5] * 0, t[:5])],
               obstacles=[(0.3, 0.3, 0.1)], ring=(0.1, 0.2), uav_radius=0.03)
    fig, ax = plt.subplots()
    draw_scene(ax, sc)
    assert ax.get_xlim()[1] >= 250 and ax.get_xlim()[0] <= -250       # metres, not units
    assert "m" in ax.get_xlabel() and "m" in ax.get_ylabel()
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert labels[:2] == ["UAV 1", "UAV 2"]
    assert any("target" in s for s in labels) and "obstacle" in labels
    assert any("ring" in s for s in labels) and any(s.startswith("every") for s in labels)
    bars = [a for a in ax.artists if isinstance(a, AnchoredSizeBar)]
    assert len(bars) == 1
    marks = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_markerfacecolor() == "white"]
    assert len(marks) == 2 and len(marks[0].get_xdata()) == 4             # 5, 10, 15, 20 s
    plt.close(fig)


def test_grid_episodes_are_the_eval_set():
    m = load_mission("s3")
    samples = sample_episodes(m, apf_policy, seed=7, k=6)
    res = evaluate(m, apf_policy, episodes=6, seed=7)
    assert sum(s.outcome == "success" for s in samples) == round(res.success_rate * 6)
    assert np.mean([s.steps for s in samples]) == pytest.approx(res.mean_steps)
    for s in samples:
        assert s.outcome in ("success", "collision", "out_of_bounds", "timeout")
        assert all(len(tr.xy) == s.steps + 1 for tr in s.scene.uavs)


def test_eval_png(tmp_path, capsys):
    png = tmp_path / "grid.png"
    assert main(["eval", "--policy", "apf", "--mission", "s3", "--episodes", "5", "--png",
                 str(png), "--png-episodes", "4"]) == 0
    assert png.stat().st_size > 20_000
    assert main(["eval", "--policy", "apf", "--mission", "s3", "--episodes", "5", "--png",
                 str(png), "--png-episodes", "0"]) == 2
    assert main(["eval", "--policy", "apf", "--mission", "s3", "--episodes", "2", "--png",
                 str(tmp_path / "no" / "dir" / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "x.png" in err[-1]
