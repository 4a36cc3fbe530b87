"""The baselines given MCDDPG's prior: mappo_shaped's reward term, mappo_bc's cloning, and
that each ships a checkpoint `uavbridge eval` flies."""

import json

import numpy as np
import pytest
import torch

from uavbridge.cli import main
from uavbridge.policies import mappo, mappo_bc, mappo_shaped
from uavbridge.sim.apf import apf_action
from uavbridge.sim.env import UavEnv


def small(mod, tmp_path, **kw):
    a = mod.Args(mission="s3", seed=0, envs=8, rollout=16, env_steps=256, threads=1,
                 actor_hidden=[32, 32], critic_hidden=[32, 32], epochs=2, minibatches=2,
                 eval_every_s=1e9, eval_episodes=4, checkpoint_every_s=1e9, log_every_s=1e9,
                 out=str(tmp_path / "p.pt"), run_dir=str(tmp_path / "run"), progress=False)
    for k, v in kw.items():
        setattr(a, k, v)
    return a


def test_shaping_bonus_is_critic2_and_bounded():
    sh = mappo_shaped.FieldShaping(0.1, anneal_steps=1000)
    rng = np.random.default_rng(0)
    force = rng.normal(0, 3, (64, 3, 2)).astype(np.float32)
    expert = apf_action(force)
    assert np.allclose(sh.bonus(expert, force, 0), 0.0, atol=1e-6)
    act = rng.uniform(-1, 1, (64, 3, 2)).astype(np.float32)
    b = sh.bonus(act, force, 0)
    assert b.shape == (64, 3) and (b <= 0).all() and (b < 0).any()
    # the worst case: a box corner against the opposite unit vector
    far = sh.bonus(np.array([[[1.0, 1.0]]], np.float32), -np.array([[[5.0, 5.0]]], np.float32), 0)
    assert far[0, 0] == pytest.approx(sh.worst_bonus, rel=1e-5) and (b >= sh.worst_bonus).all()
    assert np.allclose(sh.bonus(act, force, 500), 0.5 * b, atol=1e-6)
    assert np.allclose(sh.bonus(act, force, 2000), 0.0)


def test_shaping_off_is_mappo_bit_for_bit(tmp_path):
    """c = 0: the same run as MAPPO (the field changes no episode); c > 0 changes it."""
    mappo.train(small(mappo, tmp_path / "a"), log=lambda *x: None)
    mappo_shaped.train(small(mappo_shaped, tmp_path / "b", shape_coef=0.0), log=lambda *x: None)
    mappo_shaped.train(small(mappo_shaped, tmp_path / "c", shape_coef=0.5), log=lambda *x: None)
    fa, fb, fc = (torch.load(tmp_path / x / "run" / "final_actor.pt", weights_only=True)
                  for x in "abc")
    assert all(torch.equal(fa[k], fb[k]) for k in fa)
    assert not all(torch.equal(fa[k], fc[k]) for k in fa)


def test_cloning_moves_the_actor_to_the_expert(tmp_path):
    """Cloning alone (the budget ends with it): the shipped actor is nearer the apf action
    on unseen states than the initial one."""
    a = small(mappo_bc, tmp_path, envs=16, bc_env_steps=16 * 16 * 8, env_steps=16 * 16 * 8,
              bc_batch=256)
    out = mappo_bc.train(a, log=lambda *x: None)
    assert out["updates"] == 8  # one per rollout's worth of cloning
    env = UavEnv("s3", num_envs=64, seed=99, with_force=True)
    env.reset()
    for _ in range(20):  # states along the expert's approach
        env.step(apf_action(env.force))
    obs, want = torch.from_numpy(env.obs.copy()), torch.from_numpy(apf_action(env.force))
    torch.manual_seed(0)
    init = mappo.GaussianPolicy([32, 32], -1.2)
    mappo.ortho_init(init.mean, 0.01)
    final = torch.load(tmp_path / "run" / "final_actor.pt", weights_only=True)
    with torch.no_grad():
        init_err = float(((init.mean(obs) - want) ** 2).sum(-1).mean())
    init.mean.load_state_dict(final)
    with torch.no_grad():
        err = float(((init.mean(obs) - want) ** 2).sum(-1).mean())
    assert err < 0.6 * init_err


@pytest.mark.parametrize("algo", ["mappo_shaped", "mappo_bc"])
def test_cli_train_then_eval(tmp_path, algo, capsys):
    extra = ["--set", "bc_env_steps=128"] if algo == "mappo_bc" else []
    assert main(["train", "--algo", algo, "--mission", "s3", "--env-steps", "256", "--envs",
                 "8", "--eval-episodes", "4", "--no-progress", "--set", "rollout=16",
                 "--set", "actor_hidden=32,32", "--set", "critic_hidden=32,32", *extra,
                 "--out", str(tmp_path / "p.pt"), "--run-dir", str(tmp_path / "run")]) == 0
    capsys.readouterr()
    assert main(["eval", "--policy", str(tmp_path / "p.pt"), "--episodes", "4", "--seed", "7",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["episodes"] == 4 and 0.0 <= d["success_rate"] <= 1.0


def test_value_warmup_holds_the_actor(tmp_path):
    """After cloning, the first bc_value_rollouts PPO updates leave the actor as cloned."""
    kw = dict(bc_env_steps=128, bc_updates_per_step=2)
    mappo_bc.train(small(mappo_bc, tmp_path / "bc", env_steps=128, **kw), log=lambda *x: None)
    mappo_bc.train(small(mappo_bc, tmp_path / "held", bc_value_rollouts=1, **kw),
                   log=lambda *x: None)
    mappo_bc.train(small(mappo_bc, tmp_path / "free", bc_value_rollouts=0, **kw),
                   log=lambda *x: None)
    bc, held, free = (torch.load(tmp_path / x / "run" / "final_actor.pt", weights_only=True)
                      for x in ("bc", "held", "free"))
    assert all(torch.equal(bc[k], held[k]) for k in bc)
    assert not all(torch.equal(bc[k], free[k]) for k in bc)
