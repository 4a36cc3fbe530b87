"""MCDDPG: smoke runs of each --beta mode, the DDP weights, Critic2's gradient."""

import csv
import math

import pytest
import torch

from mcddpg_args import small_args, unpriced_s3
from uavbridge.policies.nets import actor_net
from uavbridge.policies.mcddpg import (
    DDP, actor_action_grad, critic_input, cyclic_perm, train,
)
from uavbridge.sim.apf import q_f


@pytest.mark.parametrize("beta", ["ddp", "0.7", "0", "1"])
def test_smoke_each_beta(tmp_path, beta):
    a = small_args(tmp_path, beta=beta)
    out = train(a, log=lambda *x: None)
    assert out["env_steps"] >= 512 and out["updates"] > 0
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    assert rows
    for r in rows[-3:]:
        if beta != "0":  # no Critic1 with --beta 0
            assert math.isfinite(float(r["critic_loss"]))
            assert math.isfinite(float(r["q_mean"]))
        b = float(r["beta1"])
        assert 0.0 <= b <= 1.0
        if beta != "ddp":
            assert b == float(beta)
    torch.manual_seed(0)
    init = actor_net([32, 32])
    final = torch.load(tmp_path / "run" / "final_actor.pt", weights_only=True)
    assert all(torch.isfinite(v).all() for v in final.values())
    changed = sum(float((final[k] - v).abs().sum()) for k, v in init.state_dict().items())
    assert changed > 0
    assert (tmp_path / "run" / "learning_curve.png").stat().st_size > 1000
    assert (tmp_path / "p.pt").exists()


def test_bad_beta(tmp_path):
    from uavbridge.errors import UserError
    with pytest.raises(UserError):
        train(small_args(tmp_path, beta="1.5"))
    with pytest.raises(UserError):
        train(small_args(tmp_path, beta="fast"))


# -- DDP (Eq. 32) on hand-made gradient norms -------------------------------------------
def test_ddp_constant_gradients_stay_even():
    d = DDP(beta_min=0.05)
    for _ in range(500):
        b = d.update(3.0, 0.2)
    assert b == pytest.approx(0.5)


def test_ddp_changing_critic_gets_the_weight():
    d = DDP(fast=0.1, slow=0.01, smooth=0.05, beta_min=0.05)
    for t in range(400):  # Critic1's loss gradient keeps changing, Critic2's is constant
        b = d.update(1.0 + 0.01 * t, 5.0)
    assert b > 0.9
    assert b <= 0.95 + 1e-9  # clipped to 1 − β_min
    d = DDP(fast=0.1, slow=0.01, smooth=0.05, beta_min=0.05)
    for t in range(400):
        b = d.update(5.0, 1.0 * 0.99 ** t)
    assert b < 0.1
    assert b >= 0.05 - 1e-9


def test_ddp_is_scale_free_and_ratio():
    """Relative change: scaling one critic's gradients by 1000 changes nothing; equal
    relative changes give equal weights."""
    d1, d2 = DDP(), DDP()
    for t in range(300):
        g = 1.0 + 0.02 * t
        b1 = d1.update(g, 2.0 * g)
        b2 = d2.update(1000.0 * g, 2.0 * g)
    assert b1 == pytest.approx(0.5, abs=1e-6)
    assert b2 == pytest.approx(b1, abs=1e-6)


def test_ddp_formula_one_step():
    d = DDP(fast=0.5, slow=0.1, smooth=1.0, beta_min=0.0)
    d.update(1.0, 1.0)
    b = d.update(3.0, 2.0)
    f1, s1 = 1 + 0.5 * 2, 1 + 0.1 * 2
    f2, s2 = 1 + 0.5 * 1, 1 + 0.1 * 1
    c1, c2 = abs(f1 - s1) / s1, abs(f2 - s2) / s2
    assert b == pytest.approx(c1 / (c1 + c2))


def test_ddp_ignores_nan_and_round_trips():
    d = DDP()
    d.update(1.0, 1.0)
    d.update(2.0, 1.0)
    b = d.beta1
    assert d.update(float("nan"), 1.0) == b
    e = DDP()
    e.load_state_dict(d.state_dict())
    assert e.update(3.0, 1.0) == d.update(3.0, 1.0)


def test_actor_action_grad_weights():
    g1, g2 = torch.tensor([[1.0, 0.0]]), torch.tensor([[0.0, 4.0]])
    assert torch.equal(actor_action_grad(g1, g2, 1.0, 2.0, 4.0), torch.tensor([[0.5, 0.0]]))
    assert torch.equal(actor_action_grad(g1, g2, 0.0, 2.0, 4.0), torch.tensor([[0.0, 1.0]]))
    mix = actor_action_grad(g1, g2, 0.7, 1.0, 4.0)
    assert torch.allclose(mix, torch.tensor([[0.7, 0.3]]))
    assert torch.equal(actor_action_grad(None, g2, 0.7, 1.0, 4.0), 0.3 * g2 / 4.0)


# -- Critic2 -----------------------------------------------------------------------------
def test_critic2_gradient_turns_action_toward_force():
    F = torch.tensor([[0.0, 2.0], [-1.0, -1.0], [3.0, 0.5]])
    a = torch.tensor([[1.0, 0.0], [0.5, -0.6], [-0.2, 0.9]], requires_grad=True)

    def angle(x):
        return torch.arccos((F * x).sum(-1) / (F.norm(dim=-1) * x.norm(dim=-1)))

    before = angle(a.detach())
    for _ in range(50):
        (g,) = torch.autograd.grad(q_f(F, a).sum(), a)
        # the gradient is perpendicular to a, on the side of F
        assert ((g * F).sum(-1) >= -1e-6).all()
        with torch.no_grad():
            a += 0.05 * g
    after = angle(a.detach())
    assert (after < before - 0.2).all()


def test_critic2_actor_update_aligns_policy_with_force():
    """One actor trained on the Critic2 term alone (β₁ = 0) turns toward F."""
    torch.manual_seed(1)
    actor = actor_net([32, 32])
    opt = torch.optim.Adam(actor.parameters(), lr=3e-3)
    obs = torch.randn(256, 81)
    F = torch.nn.functional.normalize(obs[:, :2] + torch.tensor([0.3, 0.0]), dim=-1)

    def mean_cos():
        with torch.no_grad():
            a = actor(obs)
            return float(((a * F).sum(-1) / a.norm(dim=-1)).mean())

    c0 = mean_cos()
    for _ in range(150):
        a = actor(obs)
        leaf = a.detach().requires_grad_(True)
        (g2,) = torch.autograd.grad(q_f(F, leaf).sum(), leaf)
        g = actor_action_grad(None, g2, 0.0, 1.0, float(g2.norm(dim=-1).mean()))
        loss = -(a * g).sum(-1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert mean_cos() > max(c0, 0.0) + 0.3


def test_critic_input_layout_and_own_gradient():
    B, N, S = 2, 3, 5
    obs, state = torch.randn(B, N, 81), torch.randn(B, S)
    act = torch.arange(B * N * 2, dtype=torch.float32).reshape(B, N, 2)
    x = critic_input(obs, state, act, cyclic_perm(N))
    assert x.shape == (B, N, 81 + S + 2 * N)
    acts = x[..., 81 + S:].reshape(B, N, N, 2)
    for i in range(N):
        assert torch.equal(acts[:, i, 0], act[:, i])                      # own first
        assert torch.equal(acts[:, i, 1], act[:, (i + 1) % N])            # then cyclic
    leaf = act.clone().requires_grad_(True)
    x = critic_input(obs, state, act, cyclic_perm(N), own_act=leaf)
    (g,) = torch.autograd.grad(x[:, 1, 81 + S:].sum(), leaf)
    assert g[:, 1].abs().sum() > 0 and g[:, 0].abs().sum() == 0 and g[:, 2].abs().sum() == 0


def test_smoke_fail_value(tmp_path):
    out = train(small_args(tmp_path, fail_value=True, mission=unpriced_s3(tmp_path)))
    assert out["updates"] > 0
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    assert math.isfinite(float(rows[-1]["critic_loss"]))


def test_smoke_nstep(tmp_path):
    out = train(small_args(tmp_path, nstep=5, fail_value=True,
                           mission=unpriced_s3(tmp_path)))
    assert out["updates"] > 0
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    assert math.isfinite(float(rows[-1]["critic_loss"]))


def test_nstep_returns_walk_one_env_and_stop_at_done():
    """Block of 2 envs: env 0 ends at its 2nd step; env 1 runs on. Hand-computed sums."""
    import numpy as np

    from uavbridge.policies.replay import ReplayBuffer
    g = 0.5
    b = ReplayBuffer(8, 1, 81, 3, block=2)
    for t in range(4):  # rewards: env 0 → 1, 2, 3, 4; env 1 → 10, 20, 30, 40
        r = np.array([[t + 1.0], [10.0 * (t + 1)]])
        done = np.array([t == 1, False], np.float32)
        nxt = np.full((2, 1, 81), float(t))
        b.add(obs=np.zeros((2, 1, 81)), state=np.zeros((2, 3)), act=np.zeros((2, 1, 2)),
              rew=r, next_obs=nxt, next_state=np.zeros((2, 3)), force=np.zeros((2, 1, 2)),
              term=done, fail=np.zeros(2), done=done)
    rng = np.random.default_rng(0)
    s = b.sample_nstep(400, 3, g, rng, torch.device("cpu"))
    got = {(round(float(x), 6), round(float(d), 6), float(o)) for x, d, o in
           zip(s["rew"][:, 0], s["disc"], s["next_obs"][:, 0, 0])}
    # starts at t = 0, 1 only (t = 2, 3 lack two written successors)
    assert got == {(1 + 0.5 * 2, 0.25, 1.0),          # env 0 from t=0: stops at its done
                   (2.0, 0.5, 1.0),                   # env 0 from t=1: done at once
                   (10 + 0.5 * 20 + 0.25 * 30, 0.125, 2.0),
                   (20 + 0.5 * 30 + 0.25 * 40, 0.125, 3.0)}
    assert float(s["term"][s["next_obs"][:, 0, 0] == 1.0].min()) == 1.0


def test_critic2_velocity_form_pulls_direction_and_speed():
    """Eq. 15 does not push an aligned action's speed; the velocity form moves a to the
    field's setpoint F/max(|F|, 1) (apf_action) in direction and size."""
    from uavbridge.policies.mcddpg import q_f_velocity
    F = torch.tensor([[3.0, 0.0], [0.4, 0.0], [0.0, 2.0]])
    a = torch.tensor([[0.3, 0.0], [0.9, 0.0], [0.5, 0.0]], requires_grad=True)
    (g0,) = torch.autograd.grad(q_f(F, a).sum(), a)
    assert torch.allclose(g0[:2], torch.zeros(2, 2), atol=1e-4)  # aligned: no push at all
    (g,) = torch.autograd.grad(q_f_velocity(F, a).sum(), a)
    assert g[0, 0] > 0 and g[1, 0] < 0          # speed up toward 1, slow down toward 0.4
    assert g[2, 0] < 0 and g[2, 1] > 0          # turn toward +y
    best = torch.tensor([[1.0, 0.0], [0.4, 0.0], [0.0, 1.0]])
    assert torch.allclose(q_f_velocity(F, best), torch.zeros(3))


def test_smoke_critic2_velocity(tmp_path):
    out = train(small_args(tmp_path, critic2="velocity", nstep=3))
    assert out["updates"] > 0
    with pytest.raises(Exception, match="critic2"):
        train(small_args(tmp_path, critic2="bogus"))


def test_critic2_obstacle_weight_grows_as_the_gap_closes():
    from uavbridge.policies.mcddpg import obstacle_weight
    from uavbridge.sim.obs_spec import OBS_DIM, OBS_OFF
    o = torch.zeros(4, OBS_DIM)
    o[:3, OBS_OFF] = 1.0                                    # slot 0 present in rows 0–2
    o[:, OBS_OFF + 3] = torch.tensor([0.0, 0.125, 0.5, 0.0])  # gaps; row 3: no obstacle
    w = obstacle_weight(o, 4.0, 0.25)
    assert torch.allclose(w, torch.tensor([5.0, 3.0, 1.0, 1.0]))


def test_smoke_critic2_obstacle_weight(tmp_path):
    a = small_args(tmp_path, mission="s4", critic2="velocity", c2_obstacle_weight=4.0)
    out = train(a)
    assert out["updates"] > 0
    w = torch.load(tmp_path / "p.pt", weights_only=True)["actor"]
    assert all(torch.isfinite(v).all() for v in w.values())
    with pytest.raises(Exception, match="c2_obstacle_weight"):
        train(small_args(tmp_path, critic2="eq15", c2_obstacle_weight=4.0))  # refused
    with pytest.raises(Exception, match="c2_obstacle_weight"):
        train(small_args(tmp_path, critic2="velocity", c2_obstacle_weight=-1.0))


def test_beta_floor_and_cap_bound_the_ddp_weight(tmp_path):
    a = small_args(tmp_path, beta_warmup=1, beta_floor=0.3, beta_cap=0.4)
    train(a, log=lambda *x: None)
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    used = [float(r["beta1"]) for r in rows if float(r["env_steps"]) >= 64]
    assert used and all(0.3 - 1e-9 <= b <= 0.4 + 1e-9 for b in used)


def test_beta_cap_ramp_and_lr_decay_follow_the_budget(tmp_path):
    # DDP starts β₁ at 0.5: capped at 0.2 early, free once the cap has risen past it
    a = small_args(tmp_path, beta_warmup=1, beta_cap=0.2, beta_cap_final=0.9,
                   cap_ramp=[0.25, 0.5], lr_final=0.1, env_steps=1024)
    train(a, log=lambda *x: None)
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    frac_beta = [(float(r["env_steps"]) / 1024, float(r["beta1"])) for r in rows]
    early = [b for f, b in frac_beta if 0.07 <= f <= 0.25]
    late = [b for f, b in frac_beta if f >= 0.6]
    assert early and all(b == pytest.approx(0.2) for b in early)
    assert late and all(0.3 < b <= 0.9 for b in late)
    R = torch.load(tmp_path / "run" / "resume.pt", weights_only=True)
    lr_end = R["opt_a"]["param_groups"][0]["lr"]
    assert lr_end == pytest.approx(a.lr_actor * 0.1, rel=0.05)


def test_beta_floor_ramp_forces_critic1_late(tmp_path):
    # DDP starts β₁ at 0.5: free early, held at the rising floor once it passes 0.5
    a = small_args(tmp_path, beta_warmup=1, beta_floor_final=0.9, cap_ramp=[0.25, 0.5],
                   env_steps=1024)
    train(a, log=lambda *x: None)
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    frac_beta = [(float(r["env_steps"]) / 1024, float(r["beta1"])) for r in rows]
    early = [b for f, b in frac_beta if 0.07 <= f <= 0.25]
    late = [b for f, b in frac_beta if f >= 0.6]
    assert early and all(b < 0.8 for b in early)
    assert late and all(b >= 0.9 - 1e-9 for b in late)


def test_cap_ramp_and_lr_final_checked(tmp_path):
    from uavbridge.errors import UserError
    for kw in ({"beta_cap_final": 1.5}, {"cap_ramp": [0.8, 0.2]}, {"lr_final": 0.0},
               {"beta_floor": 0.5, "beta_cap_final": 0.3}, {"beta_floor_final": 1.5},
               {"beta_cap": 0.35, "beta_floor_final": 0.5},
               {"beta_cap": 0.35, "beta_cap_final": 1.0, "beta_floor_final": 1.01}):
        with pytest.raises(UserError):
            train(small_args(tmp_path, **kw))


def _rotate_world(obs: torch.Tensor, th: float) -> torch.Tensor:
    """The same situation with the whole world turned by ``th`` (relative vectors and the
    heading; own position and bounds kept, which the body frame leaves alone too)."""
    from uavbridge.policies.nets import _vector_pairs
    from uavbridge.sim.obs_spec import field_names
    names = field_names()
    xs, ys = _vector_pairs()
    pairs = list(zip(xs, ys)) + [(names.index("own.cos_psi"), names.index("own.sin_psi"))]
    c, s = math.cos(th), math.sin(th)
    o = obs.clone()
    for ix, iy in pairs:
        o[:, ix], o[:, iy] = c * obs[:, ix] - s * obs[:, iy], s * obs[:, ix] + c * obs[:, iy]
    return o


def test_body_frame_actor_turns_with_the_world():
    from uavbridge.sim.env import UavEnv
    torch.manual_seed(0)
    body, world = actor_net([64, 64], "body"), actor_net([64, 64])
    with torch.no_grad():   # blind both to the absolute heading: what is left is equivariant
        body[0].weight[:, [body.ic, body.isn]] = 0.0
    world.load_state_dict(body.state_dict())       # same parameters, either frame
    obs = torch.from_numpy(UavEnv("s5", num_envs=4, seed=1).reset()).reshape(-1, 81)
    th = 0.7
    a, a_rot = body(obs), body(_rotate_world(obs, th))
    turned = torch.stack([math.cos(th) * a[:, 0] - math.sin(th) * a[:, 1],
                          math.sin(th) * a[:, 0] + math.cos(th) * a[:, 1]], -1)
    assert torch.allclose(a_rot, turned, atol=1e-5)          # equivariant
    assert (a.norm(dim=-1) <= 1 + 1e-6).all()
    w, w_rot = world(obs), world(_rotate_world(obs, th))
    assert not torch.allclose(w_rot, torch.stack(
        [math.cos(th) * w[:, 0] - math.sin(th) * w[:, 1],
         math.sin(th) * w[:, 0] + math.cos(th) * w[:, 1]], -1), atol=1e-3)  # the test can fail
    with pytest.raises(ValueError, match="frame"):
        actor_net([8], "polar")


def test_smoke_body_frame_checkpoint_round_trip(tmp_path):
    from uavbridge.mission import load_mission
    from uavbridge.policies.checkpoint import load_policy
    from uavbridge.policies.nets import BodyFrameActor
    from uavbridge.sim.env import UavEnv
    a = small_args(tmp_path, critic2="velocity", actor_frame="body")
    assert train(a)["updates"] > 0
    actor, meta = load_policy(tmp_path / "p.pt", load_mission("s3"))
    assert meta["actor_frame"] == "body" and isinstance(actor, BodyFrameActor)
    obs = torch.from_numpy(UavEnv("s3", num_envs=2, seed=0).reset())
    assert actor(obs).shape == (2, 3, 2)
    with pytest.raises(Exception, match="actor_frame"):
        train(small_args(tmp_path, actor_frame="polar"))


def test_default_out_is_the_run_folder_and_nstep_gate(tmp_path):
    """No ``out``: the policy goes to the run folder. Learning waits for n steps of every
    env even when ``learning_starts`` is smaller (an n-step sample needs them)."""
    out = train(small_args(tmp_path, out=None, nstep=5, learning_starts=0))
    assert out["out"] == str(tmp_path / "run" / "policy.pt") and out["updates"] > 0
    assert (tmp_path / "run" / "policy.pt").is_file()


@pytest.mark.parametrize("starts", [10**9, 0])
def test_actor_starts_holds_the_actor_while_the_critics_learn(tmp_path, starts):
    """``actor_starts``: before it the actor stays as it began (its critics do learn);
    without it the same run moves the actor."""
    torch.manual_seed(0)
    init = actor_net([32, 32])
    out = train(small_args(tmp_path, actor_starts=starts), log=lambda *x: None)
    assert out["updates"] > 0
    final = torch.load(tmp_path / "run" / "final_actor.pt", weights_only=True)
    changed = sum(float((final[k] - v).abs().sum()) for k, v in init.state_dict().items())
    assert (changed == 0) is (starts > 0)
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    assert math.isfinite(float(rows[-1]["critic_loss"]))  # Critic1 trained all along
