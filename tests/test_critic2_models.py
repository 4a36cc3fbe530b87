"""MCDDPG's Critic2 variants of the paper's Fig. 12–13 ablation: the ARIMA setpoint, the
replay window the LSTM critic reads, exact resume, and training runs that ship a
checkpoint `eval` flies."""

import csv
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from mcddpg_args import small_args
from uavbridge.cli import main
from uavbridge.mission import load_mission
from uavbridge.policies.critic2_models import ArimaSetpoint, LstmQ, window
from uavbridge.policies.mcddpg import train
from uavbridge.policies.replay import ReplayBuffer
from uavbridge.sim.vehicle import S_X, S_Y, STATE_DIM


def _fake_env(tgt_xy, uav_xy, steps):
    E, T = tgt_xy.shape[:2]
    tgt = np.zeros((E, T, STATE_DIM))
    tgt[..., S_X], tgt[..., S_Y] = tgt_xy[..., 0], tgt_xy[..., 1]
    uav = np.zeros((E, uav_xy.shape[1], STATE_DIM))
    uav[..., S_X], uav[..., S_Y] = uav_xy[..., 0], uav_xy[..., 1]
    return SimpleNamespace(tgt=tgt, uav=uav, steps=np.full(E, steps))


def test_arima_recovers_an_ar2_process_and_aims_ahead():
    """Target increments from a known AR(2): the fitted φ matches, and the setpoint of a UAV
    level with a target moving east points east of the target."""
    m = load_mission("s3")
    E, phi = 16, np.array([1.2, -0.3])
    ar = ArimaSetpoint(m, E, p=2, forget=1.0, horizon=40)
    rng = np.random.default_rng(0)
    pos = np.zeros((E, 1, 2))
    d_prev = d_prev2 = np.zeros((E, 1, 2))
    for t in range(300):
        d = phi[0] * d_prev + phi[1] * d_prev2 + rng.normal(0, 1e-3, (E, 1, 2))
        pos = pos + d
        d_prev2, d_prev = d_prev, d
        ar.observe(_fake_env(pos, np.zeros((E, 3, 2)), t))
    assert np.allclose(ar.phi, phi, atol=0.05)
    # a steady eastward target, a UAV 0.5 south of it: the aim leads the target east
    ar2 = ArimaSetpoint(m, 1, p=2, forget=1.0, horizon=40)
    for t in range(30):
        sp = ar2.observe(_fake_env(np.array([[[0.01 * t, 0.5]]]), np.array([[[0.29, 0.0]]]), t))
    assert sp[0, 0, 1] > 0 and sp[0, 0, 0] > 0.1
    assert np.linalg.norm(sp[0, 0]) <= 1.0 + 1e-6


def test_arima_starts_a_new_series_at_a_reset():
    m = load_mission("s3")
    ar = ArimaSetpoint(m, 1, p=2)
    for t in range(5):
        ar.observe(_fake_env(np.array([[[0.01 * t, 0.0]]]), np.zeros((1, 3, 2)), t))
    A = ar.A.copy()
    ar.observe(_fake_env(np.array([[[5.0, 5.0]]]), np.zeros((1, 3, 2)), 0))  # a reset
    assert np.array_equal(ar.A, A) and not ar.hist.any()


def test_window_stops_at_an_episode_start():
    """One env (block 1), steps 0…5, an episode ending at step 2: the window ending at step
    4 is [3, 3, 3, 4] (k = 4; steps 0–2 belong to the last episode)."""
    buf = ReplayBuffer(16, 1, 1, 1)
    for t in range(6):
        buf.add(obs=np.full((1, 1, 1), t, np.float32), state=np.zeros((1, 1), np.float32),
                act=np.zeros((1, 1, 2), np.float32), rew=np.zeros((1, 1), np.float32),
                next_obs=np.zeros((1, 1, 1), np.float32), next_state=np.zeros((1, 1), np.float32),
                done=np.array([float(t == 2)], np.float32))
    w = window(buf, np.array([4, 1, 5]), 4)[:, :, 0, 0]
    assert w.tolist() == [[3, 3, 3, 4], [0, 0, 0, 1], [3, 3, 4, 5]]


def test_lstm_q_reads_the_history():
    torch.manual_seed(0)
    q = LstmQ(5, 16, [16])
    h = torch.randn(4, 3, 6, 5)
    a = torch.randn(4, 3, 2)
    v = q(h, a)
    assert v.shape == (4, 3)
    h2 = h.clone()
    h2[:, :, 0] += 1.0  # only the oldest step differs
    assert not torch.allclose(q(h2, a), v)


def test_bad_critic2_settings(tmp_path):
    with pytest.raises(Exception, match="arima_forget"):
        train(small_args(tmp_path, critic2="arima", arima_forget=0.0))


@pytest.mark.parametrize("critic2", ["arima", "lstm"])
def test_train_resume_exactly_then_eval(tmp_path, critic2, capsys):
    """256 + 256 env-steps with a resume in between == 512 straight (Critic2's state too),
    and the shipped actor is one `uavbridge eval` flies."""
    kw = dict(critic2=critic2, nstep=3, learning_starts=64)
    out = train(small_args(tmp_path / "a", env_steps=512, **kw), log=lambda *x: None)
    assert out["updates"] > 0
    train(small_args(tmp_path / "b", env_steps=256, **kw), log=lambda *x: None)
    train(small_args(tmp_path / "b", env_steps=512, resume=str(tmp_path / "b" / "run"), **kw),
          log=lambda *x: None)
    ra, rb = (torch.load(tmp_path / x / "run" / "resume.pt", weights_only=True) for x in "ab")
    nets = ["actor", "critic"] + (["c2_net", "c2_net_t"] if critic2 == "lstm" else [])
    for net in nets:
        assert all(torch.isfinite(v).all() for v in ra[net].values()), net
        assert all(torch.equal(ra[net][k], rb[net][k]) for k in ra[net]), net
    if critic2 == "arima":
        assert all(torch.equal(ra["arima"][k], rb["arima"][k]) for k in ra["arima"])
        assert ra["buffer"]["force"].abs().sum() > 0  # the setpoints were stored
    assert torch.equal(ra["buffer"]["force"], rb["buffer"]["force"])
    rows = list(csv.DictReader(open(tmp_path / "a" / "run" / "progress.csv")))
    assert math.isfinite(float(rows[-1]["grad_c2"]))
    # Fig. 12(a): the learned Critic2 logs its TD loss; the statistical one has none
    assert math.isfinite(float(rows[-1]["c2_loss"])) == (critic2 == "lstm")
    capsys.readouterr()
    assert main(["eval", "--policy", str(tmp_path / "a" / "p.pt"), "--episodes", "4",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 4
