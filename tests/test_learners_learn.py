"""Every learner learns: each must clear a bar on a small, quickly learnable task
(``tests/data/reach.yaml``: one point mass, one static goal, 25 steps) within a fixed
env-step budget, so a broken learner fails here instead of scoring a silent 0 in a sweep.

The bar is the deterministic actor's success rate on the run's closing evaluation
(:data:`EVAL_EPISODES` episodes on the held-out evaluation seed). A random policy reaches
the goal in well under 5 % of these episodes, the apf expert in all of them; a learner with
a zero learning rate stays near random and fails the bar.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from uavbridge.mission import load_mission
from uavbridge.sim.rollout import evaluate, random_policy

REACH = str(Path(__file__).parent / "data" / "reach.yaml")
BAR = 0.5
"""Success rate every learner must reach within its budget."""
EVAL_EPISODES = 200

_NETS = dict(actor_hidden=[64, 64], critic_hidden=[64, 64], threads=1, seed=0,
             eval_every_s=1e9, eval_episodes=EVAL_EPISODES, checkpoint_every_s=1e9,
             log_every_s=1e9, progress=False)
_OFF = dict(envs=16, buffer_size=50_000, batch_size=128, learning_starts=512, nstep=3)
_SAC = dict(_OFF, lr_actor=1e-3, alpha_init=0.02)
# per learner: env-step budget and the settings that make the task quick to learn
CASES = {
    "mcddpg": dict(_OFF, env_steps=6_000, noise_decay_steps=20_000, beta_warmup=4_000),
    "maddpg": dict(_OFF, env_steps=8_000, noise_decay_steps=20_000),
    "masac": dict(_SAC, env_steps=6_000),
    "isac": dict(_SAC, env_steps=8_000),
    "mappo": dict(env_steps=16_000, envs=32, rollout=25, minibatches=2),
    "ippo": dict(env_steps=16_000, envs=32, rollout=25, minibatches=2),
}


def train_reach(algo: str, tmp_path: Path, **overrides) -> dict:
    mod = importlib.import_module(f"uavbridge.policies.{algo}")
    a = mod.Args(mission=REACH, out=str(tmp_path / "p.pt"), run_dir=str(tmp_path / "run"),
                 **_NETS, **CASES[algo])
    for k, v in overrides.items():
        setattr(a, k, v)
    return mod.train(a, log=lambda *x: None)


def test_random_policy_fails_the_bar():
    res = evaluate(load_mission(REACH), random_policy(0), EVAL_EPISODES, seed=7)
    assert res.success_rate < 0.1 < BAR


@pytest.mark.parametrize("algo", sorted(CASES))
def test_learner_learns_reach(tmp_path, algo):
    out = train_reach(algo, tmp_path)
    figs = out["best_eval"]
    assert figs is not None, f"{algo}: no evaluation ran"
    assert figs["success_rate"] >= BAR, (f"{algo}: success {figs['success_rate']:.3f} after "
                                         f"{out['env_steps']} env-steps, bar {BAR}")
