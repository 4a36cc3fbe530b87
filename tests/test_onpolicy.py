"""MAPPO / IPPO: smoke runs, GAE by hand, ValueNorm, the PPO step's sign, exact resume, CLI."""

import csv
import json
import math
import subprocess
import sys
from types import SimpleNamespace

import pytest
import torch
from mcddpg_args import unpriced_s3

from uavbridge.mission import MISSIONS_DIR, load_mission
from uavbridge.policies import ippo, mappo
from uavbridge.policies.algos import ALGOS as ALGO_NAMES
from uavbridge.policies.algos import algo_module
from uavbridge.policies.checkpoint import load_policy
from uavbridge.policies.onpolicy import GaussianPolicy, NoNorm, ValueNorm, gae, ppo_update

ALGOS = {a: algo_module(a) for a in ALGO_NAMES if issubclass(algo_module(a).Args, mappo.Args)}


def small(mod, tmp_path, **kw):
    """A tiny configuration: 8 envs × 16-step rollouts, 32-wide nets, seconds of CPU."""
    a = mod.Args(mission="s3", seed=0, envs=8, rollout=16, env_steps=512, threads=1,
                 actor_hidden=[32, 32], critic_hidden=[32, 32], epochs=2, minibatches=2,
                 clip_vloss=True, ent_coef=0.01, eval_every_s=1e9, eval_episodes=8,
                 checkpoint_every_s=1e9, log_every_s=0.0, out=str(tmp_path / "p.pt"),
                 run_dir=str(tmp_path / "run"), progress=False)
    if hasattr(a, "bc_env_steps"):  # mappo_bc: one rollout's worth of cloning, then PPO
        a.bc_env_steps = 128
    for k, v in kw.items():
        setattr(a, k, v)
    return a


def _resume(path):
    return torch.load(path / "run" / "resume.pt", weights_only=True)


@pytest.mark.parametrize("algo", ALGOS)
def test_smoke(tmp_path, algo):
    mod = ALGOS[algo]
    mod.train(small(mod, tmp_path / "init", env_steps=0), log=lambda *x: None)
    out = mod.train(small(mod, tmp_path / "t", fail_value=True, mission=unpriced_s3(tmp_path)),
                    log=lambda *x: None)
    assert out["algo"] == algo and out["env_steps"] == 512 and out["updates"] == 4
    rows = list(csv.DictReader(open(tmp_path / "t" / "run" / "progress.csv")))
    assert rows
    for k in ("pg_loss", "v_loss", "entropy", "approx_kl", "std"):
        assert math.isfinite(float(rows[-1][k])), k
    init = torch.load(tmp_path / "init" / "run" / "final_actor.pt", weights_only=True)
    final = torch.load(tmp_path / "t" / "run" / "final_actor.pt", weights_only=True)
    assert init.keys() == final.keys()
    assert sum(float((final[k] - init[k]).abs().sum()) for k in init) > 0
    actor, meta = load_policy(tmp_path / "t" / "p.pt", load_mission("s3"))
    assert meta["algo"] == algo and meta["actor_layers"] == [81, 32, 32, 2]
    for k, v in actor.state_dict().items():  # the only evaluation ran at the end
        assert torch.equal(v, final[k])
    # MAPPO's value net (and its variants') sees own obs + the global state (32 for s3),
    # IPPO's own obs only
    w0 = _resume(tmp_path / "t")["critic"]["0.weight"]
    assert w0.shape[1] == (81 if algo == "ippo" else 81 + 32)


def test_timeouts_bootstrap(tmp_path):
    """A 12-step mission: every rollout crosses timeouts (the V(final_obs) path)."""
    text = (MISSIONS_DIR / "s3.yaml").read_text().replace("max_steps: 200", "max_steps: 12")
    assert "max_steps: 12" in text
    (tmp_path / "short.yaml").write_text(text)
    out = mappo.train(small(mappo, tmp_path, mission=str(tmp_path / "short.yaml")),
                      log=lambda *x: None)
    assert out["episodes"] >= 8 * (64 // 12)  # 64 steps per env, ≤ 12 per episode
    row = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))[-1]
    assert float(row["ep_len"]) <= 12
    assert math.isfinite(float(row["v_loss"])) and math.isfinite(float(row["pg_loss"]))


def test_bad_args(tmp_path):
    from uavbridge.errors import UserError
    with pytest.raises(UserError, match="rollout"):
        mappo.train(small(mappo, tmp_path, rollout=0))
    with pytest.raises(UserError, match="budget"):
        ippo.train(small(ippo, tmp_path, env_steps=None))


# -- GAE by hand ---------------------------------------------------------------------------
def test_gae_hand_computed():
    """γ 0.9, λ 0.5. Env 0: a timeout at t=1 (bootstrapped with V(final) = 7) and a
    termination at t=3 (bootstrap 0); env 1: no episode end (bootstrap V_T = 50)."""
    T = 4
    rew = torch.tensor([1.0, 2.0, 3.0, 4.0])[:, None, None].expand(T, 2, 2).clone()
    val = torch.tensor([10.0, 20.0, 30.0, 40.0])[:, None, None].expand(T, 2, 2).clone()
    last = torch.full((2, 2), 50.0)
    done = torch.tensor([[0, 0], [1, 0], [0, 0], [1, 0]], dtype=torch.float32)[..., None]
    boot = torch.zeros(T, 2, 2)
    boot[1, 0] = 7.0
    adv = gae(rew, val, last, done, boot, 0.9, 0.5)
    # env 0: δ3 = 4 − 40; δ2 = 3 + .9·40 − 30; δ1 = 2 + .9·7 − 20 (cut); δ0 = 1 + .9·20 − 10
    e0 = [9 + 0.45 * -11.7, -11.7, 9 + 0.45 * -36.0, -36.0]
    # env 1: every δ = 9; A_t = 9 + 0.45 A_{t+1}
    e1 = [15.692625, 14.8725, 13.05, 9.0]
    for i in range(2):  # both UAVs alike (done broadcasts over N)
        assert adv[:, 0, i].tolist() == pytest.approx(e0)
        assert adv[:, 1, i].tolist() == pytest.approx(e1)


def test_gae_lambda_one_is_the_bootstrapped_return():
    torch.manual_seed(0)
    T = 6
    rew, val = torch.randn(T, 1, 1), torch.randn(T, 1, 1)
    last, done, boot = torch.tensor([[2.0]]), torch.zeros(T, 1, 1), torch.zeros(T, 1, 1)
    ret = gae(rew, val, last, done, boot, 0.9, 1.0) + val
    g = 2.0
    for t in reversed(range(T)):
        g = float(rew[t]) + 0.9 * g
        assert float(ret[t]) == pytest.approx(g, abs=1e-5)


# -- ValueNorm ------------------------------------------------------------------------------
def test_value_norm_round_trip_and_statistics():
    vn = ValueNorm(beta=0.9)
    x = torch.linspace(-3.0, 7.0, 101)
    assert torch.equal(vn.normalize(x), x)  # identity before any update
    torch.manual_seed(0)
    data = 4.0 + 3.0 * torch.randn(200, 64)
    for row in data:
        vn.update(row)
    m, s = vn.stats()
    assert m == pytest.approx(4.0, abs=0.5) and s == pytest.approx(3.0, abs=0.5)
    assert torch.allclose(vn.denormalize(vn.normalize(x)), x, atol=1e-5)
    assert torch.allclose(vn.normalize(vn.denormalize(x)), x, atol=1e-5)
    # debiasing: a single update already gives that batch's own statistics
    one = ValueNorm(beta=0.99999)
    one.update(torch.tensor([1.0, 3.0]))
    assert one.stats() == pytest.approx((2.0, 1.0))
    back = ValueNorm()
    back.load_state_dict(vn.state_dict())
    assert back.stats() == vn.stats()
    nn_ = NoNorm()
    nn_.update(data[0])
    assert torch.equal(nn_.normalize(x), x) and torch.equal(nn_.denormalize(x), x)


# -- the policy and the PPO step -------------------------------------------------------------
def test_gaussian_policy_log_prob():
    torch.manual_seed(0)
    pol = GaussianPolicy([16], log_std_init=-0.5)
    obs = torch.randn(10, 3, 81)
    act, logp = pol.sample(obs, torch.Generator().manual_seed(1))
    ref = torch.distributions.Normal(pol.mean(obs), pol.log_std.exp()).log_prob(act).sum(-1)
    assert torch.allclose(logp, ref, atol=1e-5)
    assert torch.allclose(pol.log_prob(obs, act), ref, atol=1e-5)
    ent = torch.distributions.Normal(torch.zeros(2), pol.log_std.exp()).entropy().sum()
    assert float(pol.entropy()) == pytest.approx(float(ent))


def test_ppo_update_moves_toward_positive_advantages():
    torch.manual_seed(0)
    pol = GaussianPolicy([16], log_std_init=-1.0)
    critic = torch.nn.Linear(81, 1)
    obs = torch.randn(256, 81)
    with torch.no_grad():
        mean0 = pol.mean(obs)
    act = mean0 + torch.where(torch.arange(256)[:, None] % 2 == 0, 0.3, -0.3).expand(256, 2)
    adv = torch.where(torch.arange(256) % 2 == 0, 1.0, -1.0)  # the "+0.3" actions paid
    batch = {"obs": obs, "act": act, "logp": pol.log_prob(obs, act).detach(), "vin": obs,
             "val": torch.zeros(256), "target": torch.ones(256), "adv": adv}
    args = SimpleNamespace(epochs=4, minibatches=2, clip=0.2, clip_vloss=True, ent_coef=0.0,
                           max_grad_norm=10.0, target_kl=None)
    opt_a = torch.optim.Adam(pol.parameters(), lr=1e-2)
    opt_c = torch.optim.Adam(critic.parameters(), lr=1e-2)
    st = ppo_update(pol, critic, opt_a, opt_c, batch, args, torch.Generator().manual_seed(0))
    with torch.no_grad():
        assert float((pol.mean(obs) - mean0).mean()) > 0.01
        assert float(critic(obs).mean()) > 0.0
    assert st["clipfrac"] >= 0.0 and math.isfinite(st["approx_kl"])


# -- exact resume ---------------------------------------------------------------------------
@pytest.mark.parametrize("algo", ALGOS)
def test_exact_resume(tmp_path, algo):
    """256 + 256 env-steps with a resume in between == 512 straight, bit for bit."""
    mod = ALGOS[algo]
    mod.train(small(mod, tmp_path / "a"), log=lambda *x: None)
    mod.train(small(mod, tmp_path / "b", env_steps=256), log=lambda *x: None)
    out = mod.train(small(mod, tmp_path / "b", resume=str(tmp_path / "b" / "run")),
                    log=lambda *x: None)
    assert out["env_steps"] == 512
    ra, rb = _resume(tmp_path / "a"), _resume(tmp_path / "b")
    for net in ("policy", "critic"):
        for k in ra[net]:
            assert torch.equal(ra[net][k], rb[net][k]), (net, k)
    assert ra["vnorm"] == rb["vnorm"]
    assert torch.equal(ra["gen"], rb["gen"]) and torch.equal(ra["obs"], rb["obs"])
    assert ra["counters"]["updates"] == rb["counters"]["updates"] == 4
    assert ra["counters"]["episodes"] == rb["counters"]["episodes"]
    fa = torch.load(tmp_path / "a" / "run" / "final_actor.pt", weights_only=True)
    fb = torch.load(tmp_path / "b" / "run" / "final_actor.pt", weights_only=True)
    assert all(torch.equal(fa[k], fb[k]) for k in fa)


def test_resume_mismatch(tmp_path):
    from uavbridge.errors import CheckpointError
    mappo.train(small(mappo, tmp_path, env_steps=128), log=lambda *x: None)
    with pytest.raises(CheckpointError, match="--rollout"):
        mappo.train(small(mappo, tmp_path, rollout=8, resume=str(tmp_path / "run")))


# -- the CLI --------------------------------------------------------------------------------
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "uavbridge.cli", *args], capture_output=True,
                          text=True, timeout=180)


CLI = ["train", "--algo", "mappo", "--mission", "s3", "--env-steps", "256", "--envs", "8",
       "--eval-episodes", "4", "--no-progress", "--set", "rollout=16",
       "--set", "actor_hidden=32,32", "--set", "critic_hidden=32,32"]


def test_cli_train_mappo(tmp_path):
    r = _cli(*CLI, "--out", str(tmp_path / "p.pt"), "--run-dir", str(tmp_path / "run"),
             "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["algo"] == "mappo" and d["env_steps"] == 256
    assert json.loads((tmp_path / "run" / "args.json").read_text())["rollout"] == 16


def test_cli_refuses_beta(tmp_path, capsys):
    from uavbridge.cli import main
    # in this process: the refusal comes before any training
    rc = main([*CLI, "--out", str(tmp_path / "p.pt"), "--run-dir", str(tmp_path / "run"),
               "--beta", "0.5"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "Traceback" not in err and "--beta" in err
    assert not (tmp_path / "run").exists()
