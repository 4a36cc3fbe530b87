"""The off-policy baselines (MADDPG, MASAC, ISAC): smoke runs, the shipped checkpoint,
SAC's entropy tuning and export, exact resume, the CLI."""

import csv
import importlib
import math

import numpy as np
import pytest
import torch

from mcddpg_args import unpriced_s3

from uavbridge.cli import main
from uavbridge.errors import CheckpointError
from uavbridge.mission import load_mission
from uavbridge.policies.algos import ALGOS as ALGO_NAMES
from uavbridge.policies.algos import algo_module
from uavbridge.policies.checkpoint import load_policy
from uavbridge.policies.evaluation import torch_policy
from uavbridge.policies.learner import OffPolicyArgs
from uavbridge.policies.masac import (
    export_deterministic, gaussian_actor, policy_losses, sample_action,
)
from uavbridge.policies.nets import actor_net
from uavbridge.sim.rollout import evaluate

# the off-policy baselines (MCDDPG has its own tests: test_mcddpg.py)
ALGOS = [a for a in ALGO_NAMES if a != "mcddpg" and issubclass(algo_module(a).Args, OffPolicyArgs)]


def small_args(algo, tmp_path, **kw):
    """A tiny configuration: a few hundred env-steps, about a second of CPU."""
    mod = importlib.import_module(f"uavbridge.policies.{algo}")
    a = mod.Args(mission="s3", seed=0, envs=8, env_steps=512, threads=1,
                 actor_hidden=[32, 32], critic_hidden=[32, 32], buffer_size=3000,
                 batch_size=48, learning_starts=64, nstep=5,
                 eval_every_s=1e9, eval_episodes=8, checkpoint_every_s=1e9, log_every_s=0.0,
                 out=str(tmp_path / "p.pt"), run_dir=str(tmp_path / "run"), progress=False)
    for k, v in kw.items():
        setattr(a, k, v)
    return mod, a


def _initial_actor(algo):
    """The deterministic actor a run with seed 0 starts from."""
    torch.manual_seed(0)
    if algo == "maddpg":
        return actor_net([32, 32])
    return export_deterministic(gaussian_actor([32, 32]), actor_net([32, 32]))


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("nstep", [1, 5])
def test_smoke(tmp_path, algo, nstep):
    mod, a = small_args(algo, tmp_path, nstep=nstep)
    if nstep > 1:  # the fail_value path, on a mission that does not price failure itself
        a.fail_value, a.mission = True, unpriced_s3(tmp_path)
    if algo == "maddpg" and nstep == 1:
        a.act_reg = 0.0  # both paths of the pre-tanh penalty
    out = mod.train(a, log=lambda *x: None)
    assert out["algo"] == algo and out["env_steps"] >= 512 and out["updates"] > 0
    rows = list(csv.DictReader(open(tmp_path / "run" / "progress.csv")))
    assert rows
    for r in rows[-3:]:
        for k in ("critic_loss", "q_mean", "actor_loss"):
            assert math.isfinite(float(r[k])), (k, r[k])
        if algo != "maddpg":
            assert 0.0 < float(r["alpha"]) and math.isfinite(float(r["entropy"]))
    final = torch.load(tmp_path / "run" / "final_actor.pt", weights_only=True)
    init = _initial_actor(algo).state_dict()
    assert set(final) == set(init)
    assert all(torch.isfinite(v).all() for v in final.values())
    assert sum(float((final[k] - v).abs().sum()) for k, v in init.items()) > 0
    # the shipped checkpoint: MCDDPG's format, loads, flies deterministically
    m = load_mission("s3")
    actor, meta = load_policy(tmp_path / "p.pt", m)
    assert meta["algo"] == algo and meta["actor_layers"] == [81, 32, 32, 2]
    r1 = evaluate(m, torch_policy(actor), 4, seed=3).summary()
    r2 = evaluate(m, torch_policy(actor), 4, seed=3).summary()
    assert r1 == r2


def test_sac_export_gives_the_deterministic_action():
    torch.manual_seed(1)
    net = gaussian_actor([32, 32])
    with torch.no_grad():  # a non-trivial last layer
        for p in net.parameters():
            p.add_(0.3 * torch.randn_like(p))
    det = export_deterministic(net, actor_net([32, 32]))
    obs = torch.randn(64, 3, 81)
    with torch.no_grad():
        want = torch.tanh(net(obs)[..., :2])
        got = det(obs)
    assert torch.allclose(got, want, atol=1e-6, rtol=0)
    # sampled actions stay in the action box, their log-density finite even where tanh
    # saturates in float32
    with torch.no_grad():
        a, logp = sample_action(net, obs[:1].expand(4000, 3, 81))
    assert a.abs().max() <= 1.0 and torch.isfinite(logp).all()


def test_sac_export_round_trips_through_the_checkpoint(tmp_path):
    mod, a = small_args("masac", tmp_path, env_steps=256)
    mod.train(a, log=lambda *x: None)
    R = torch.load(tmp_path / "run" / "resume.pt", weights_only=True)
    net = gaussian_actor([32, 32])
    net.load_state_dict(R["actor"])
    shipped, _ = load_policy(tmp_path / "p.pt", load_mission("s3"))
    final = actor_net([32, 32])
    final.load_state_dict(torch.load(tmp_path / "run" / "final_actor.pt", weights_only=True))
    obs = torch.randn(32, 81)
    with torch.no_grad():
        # the run's only evaluation is at its end: shipped = final = tanh(μ) of the last actor
        assert torch.equal(shipped(obs), final(obs))
        assert torch.allclose(final(obs), torch.tanh(net(obs)[..., :2]), atol=1e-6, rtol=0)


@pytest.mark.parametrize("alpha0", [1.0, 1e-3])
def test_alpha_tracks_target_entropy(alpha0):
    """A toy bandit with a peaked Q: from α far too large or far too small, the automatic
    tuning brings the policy's entropy to the target (−2) and α to the same value."""
    torch.manual_seed(0)
    net = gaussian_actor([32, 32])
    obs = torch.randn(128, 81)
    log_alpha = torch.tensor(math.log(alpha0), requires_grad=True)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    opt_al = torch.optim.Adam([log_alpha], lr=3e-2)
    ent = []
    for _ in range(400):
        lp, la, logp = policy_losses(net, log_alpha, obs,
                                     lambda act: -10.0 * ((act - 0.3) ** 2).sum(-1), -2.0)
        opt.zero_grad(); lp.backward(); opt.step()
        opt_al.zero_grad(); la.backward(); opt_al.step()
        ent.append(float(-logp.mean()))
    assert abs(np.mean(ent[-50:]) + 2.0) < 0.4
    alpha = float(log_alpha.detach().exp())
    assert 0.08 < alpha < 0.3  # both starts end near 0.16


@pytest.mark.parametrize("algo", ALGOS)
def test_exact_resume(tmp_path, algo):
    """256 + 256 env-steps with a resume in between == 512 straight, bit for bit."""
    mod, a = small_args(algo, tmp_path / "a", env_steps=512)
    mod.train(a, log=lambda *x: None)
    mod, b = small_args(algo, tmp_path / "b", env_steps=256)
    mod.train(b, log=lambda *x: None)
    mod, b2 = small_args(algo, tmp_path / "b", env_steps=512, resume=str(tmp_path / "b" / "run"))
    assert mod.train(b2, log=lambda *x: None)["env_steps"] == 512
    ra = torch.load(tmp_path / "a" / "run" / "resume.pt", weights_only=True)
    rb = torch.load(tmp_path / "b" / "run" / "resume.pt", weights_only=True)
    nets = ["actor", "actor_t", "critic", "critic_t"] if algo == "maddpg" else \
        ["actor", "critics", "critics_t"]
    for net in nets:
        for k in ra[net]:
            assert torch.equal(ra[net][k], rb[net][k]), (net, k)
    if algo != "maddpg":
        assert torch.equal(ra["log_alpha"], rb["log_alpha"])
    assert ra["counters"]["updates"] == rb["counters"]["updates"] > 0
    assert ra["rng"] == rb["rng"]
    if algo != "maddpg":
        assert torch.equal(ra["policy_rng"], rb["policy_rng"])
    assert torch.equal(ra["buffer"]["obs"], rb["buffer"]["obs"])
    assert torch.equal(ra["obs"], rb["obs"])


def test_resume_mismatch(tmp_path):
    mod, a = small_args("maddpg", tmp_path, env_steps=128)
    mod.train(a, log=lambda *x: None)
    with pytest.raises(CheckpointError, match="--envs"):
        mod.train(small_args("maddpg", tmp_path, envs=4, resume=str(tmp_path / "run"))[1])
    with pytest.raises(CheckpointError, match="no resume checkpoint"):
        mod.train(small_args("maddpg", tmp_path, resume=str(tmp_path / "nowhere"))[1])


@pytest.mark.parametrize("algo", ["maddpg", "isac"])
def test_cli_train_and_resume(tmp_path, algo, capsys):
    common = ["--envs", "8", "--no-progress", "--json", "--eval-episodes", "4"]
    sets = ["--set", "actor_hidden=32,32", "--set", "critic_hidden=32,32", "--set",
            "learning_starts=64", "--set", "batch_size=48", "--set", "buffer_size=3000",
            "--set", "nstep=3"]
    run_dir = tmp_path / "run"
    assert main(["train", "--algo", algo, "--mission", "s3", "--env-steps", "256",
                 "--out", str(tmp_path / "p.pt"), "--run-dir", str(run_dir), *common,
                 *sets]) == 0
    assert main(["train", "--resume", str(run_dir), "--env-steps", "384", *common]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    import json
    first, second = json.loads(out[-2]), json.loads(out[-1])
    assert first["algo"] == second["algo"] == algo and second["env_steps"] == 384
    _, meta = load_policy(tmp_path / "p.pt", load_mission("s3"))
    assert meta["algo"] == algo and meta["args"]["nstep"] == 3
