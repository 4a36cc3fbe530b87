"""``uavbridge analyze`` (paper Table I): the samples it draws and the command's output."""

import json

import numpy as np
import pytest

from uavbridge.cli import main
from uavbridge.complexity import MAX_ATOM_SHARE, PAPER_TABLE_I, collect, continuous
from uavbridge.mission import load_mission
from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.rollout import apf_policy


def run(capsys, *args) -> tuple[int, str, str]:
    rc = main(["analyze", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_collect_draws_one_step_per_episode():
    m = load_mission("s4")
    s = collect(m, apf_policy, episodes=11, seed=1)
    assert s.replay.shape == (11, 6, OBS_DIM + 2)
    assert s.own.shape == (11, 6, 7) and s.target.shape == (11, 2, 4)
    # the three records of a row come from one step: own x, y and action agree
    np.testing.assert_allclose(s.replay[..., :2], s.own[..., :2], atol=1e-6)
    np.testing.assert_array_equal(s.replay[..., -2:], s.own[..., -2:])
    # rows are steps of different episodes, not one episode's start
    assert len(np.unique(s.target[:, 0, 0])) == 11


def test_atom_columns_are_left_out():
    rng = np.random.default_rng(0)
    n, atom = 1000, int(MAX_ATOM_SHARE * 1000)
    data = np.stack([rng.normal(size=n), np.zeros(n),                        # constant
                     np.r_[np.ones(atom + 1), rng.normal(size=n - atom - 1)],  # an atom
                     np.r_[np.ones(atom), rng.normal(size=n - atom)]], axis=1)  # ties: kept
    assert continuous(data).tolist() == [True, False, False, True]


def test_s3_json_fields(capsys):
    rc, out, err = run(capsys, "--mission", "s3", "--episodes", "40", "--seed", "2", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert (d["mission"], d["policy"], d["episodes"], d["seed"]) == ("s3", "apf", 40, 2)
    u, t = d["uav"], d["target"]
    assert (u["count"], t["count"]) == (3, 1)
    assert 0 < u["dim"] == len(u["columns"]) < u["dim_recorded"] == OBS_DIM + 2
    assert "task.ring_inner" not in u["columns"] and "own.x" in u["columns"]
    assert len(u["de_per_agent"]) == 3 and u["de"] == pytest.approx(np.mean(u["de_per_agent"]))
    assert u["de_per_dim"] == pytest.approx(u["de"] / u["dim"])
    assert np.array(d["mi_per_pair"]).shape == (3, 1) and d["mi"] == pytest.approx(
        np.mean(d["mi_per_pair"]))
    assert d["mi_dims"][1] == t["dim"] <= 4 and np.isfinite(d["mi"])
    assert d["paper"] == PAPER_TABLE_I[(3, 1)] == {"dim": 12, "de": 0.450, "mi": 0.725}


def test_text_puts_ours_next_to_the_paper(capsys):
    rc, out, err = run(capsys, "--mission", "s4", "--episodes", "20", "--policy", "random")
    assert rc == 0, err
    assert "paper, 6 UAVs and 2 targets" in out
    assert "0.643" in out and "0.607" in out and "mutual information" in out


@pytest.mark.parametrize("args,msg", [
    (["--episodes", "5"], "--episodes 5"),
    (["--seed", "-1"], "--seed"),
    (["--mission", "nope"], "nope"),
    (["--policy", "missing.pt"], "missing.pt"),
])
def test_bad_input_is_one_line_exit_2(capsys, args, msg):
    rc, out, err = run(capsys, *args)
    assert rc == 2 and msg in err, err
    assert len(err.strip().splitlines()) == 1 and not out
