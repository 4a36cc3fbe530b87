"""MADDPG baseline (Lowe et al. 2017, "Multi-Agent Actor-Critic for Mixed Cooperative-
Competitive Environments"), with parameter sharing. One file, CleanRL style: the
arguments, the update and a flat training loop; buffer, networks, the n-step TD target and
the resume plumbing come from ``replay.py``, ``nets.py``, ``critics.py`` and ``learner.py``,
logging / evaluation / checkpoint selection from ``runlog.py`` — exactly as MCDDPG's.

* **Actor** μθ: MCDDPG's — an MLP 81 → 256 → 256 → 2, tanh, on one UAV's local
  observation, one set of weights for all N UAVs (this is what ships).
* **Centralized critics** Q_i(o_i, s, a_i, a_{i+1}, …, a_{i−1}): one per agent in MADDPG;
  with parameter sharing they are *one* network evaluated per agent on
  :func:`~uavbridge.policies.critics.critic_input` — own observation, the env's global
  state, own action first, then the others' in cyclic order — exactly MCDDPG's Critic1.
  Each agent's sample is trained on that agent's own reward. Targets for actor and
  critic, soft updates with ``tau``.
* **Critic target** ``y_i = r_i + γ (1 − term) Q'_i(o'_i, s', μ'(o'_1), …, μ'(o'_N))``;
  with ``nstep``/``fail_value`` as MCDDPG's (``docs/mcddpg.md``).
* **Actor update** (MADDPG's): ``∇θ E[Q_i(o_i, s, μθ(o_i), a_others)]`` with the others'
  actions *from the replay buffer* (the original paper and code), the own action from the
  current actor. No potential field, no critic weights: that is MCDDPG's addition.
* Exploration: Gaussian noise on the actions, σ decaying linearly (MCDDPG's schedule).
* ``act_reg``: the original MADDPG code's penalty on the actor's pre-tanh output (1e-3).

Recommended: ``--set nstep=5`` (``act_reg`` 1e-3 is the default); on a mission whose env
does not price a failure (``rewards.failure_penalty``) also ``--set fail_value=true``, or
the UAVs learn to crash.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, fields

import numpy as np
import torch
from torch import nn

from uavbridge.policies.critics import critic_input, cyclic_perm, soft_update, td_target
from uavbridge.policies.learner import (
    OffPolicyArgs, env_step_and_learn, env_world, start_or_resume, training_state,
)
from uavbridge.policies.nets import actor_net, mlp
from uavbridge.policies.replay import ReplayBuffer, sample_batch
from uavbridge.policies.runlog import Run
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import OBS_DIM


@dataclass
class Args(OffPolicyArgs):
    """MADDPG's arguments: :class:`~uavbridge.policies.learner.OffPolicyArgs` (budget, env,
    network sizes, learning rates, γ, τ, replay, ``nstep``, ``fail_value``, evaluation,
    output) and the exploration noise below."""

    noise_std: float = 0.3
    """Gaussian exploration noise on each action component at the start"""
    noise_final: float = 0.1
    """noise std after noise_decay_steps env-steps (linear decay)"""
    noise_decay_steps: int = 5_000_000
    """env-steps over which the noise decays"""
    act_reg: float = 1e-3
    """weight of the original MADDPG code's penalty on the actor's pre-tanh output,
    ``act_reg · E[u²]`` with a = tanh(u) (its ``p_reg``, 1e-3 there): keeps the actor out
    of tanh's saturation, where ∇ₐQ no longer reaches it (without it, 30–40 % of the s3
    actions sat at |a| > 0.99 after 3 min and every UAV crashed within 20 steps); 0 = off"""


def train(args: Args, log=print) -> dict:
    """Train per ``args``; returns :meth:`Run.finish`'s summary."""
    dev, mission, rng = args.prepare()
    env = UavEnv(mission, num_envs=args.envs, seed=args.seed, **env_world(args))
    E, N, S = env.num_envs, env.num_uavs, env.state_dim
    perm = cyclic_perm(N).to(dev)

    actor = actor_net(args.actor_hidden).to(dev)
    critic = mlp([OBS_DIM + S + 2 * N, *args.critic_hidden, 1]).to(dev)  # per-agent input
    actor_t, critic_t = copy.deepcopy(actor), copy.deepcopy(critic)
    opt_a = torch.optim.Adam(actor.parameters(), lr=args.lr_actor)
    opt_c = torch.optim.Adam(critic.parameters(), lr=args.lr_critic)
    buf = ReplayBuffer(max(args.buffer_size // N, 4 * E), N, OBS_DIM, S, block=E)
    batch_env = max(1, args.batch_size // N)
    fail_v = args.fail_bootstrap(mission)
    parts = {"actor": actor, "actor_t": actor_t, "critic": critic, "critic_t": critic_t,
             "opt_a": opt_a, "opt_c": opt_c}

    run = Run("maddpg", args, mission, E, log=log,
              extra_prog_cols=("critic_loss", "q_mean", "actor_loss", "noise"))
    c = run.counters
    last = {"loss_c": float("nan"), "q": float("nan"), "loss_a": float("nan")}
    obs, state = start_or_resume(args, mission, parts, env, run, buf, rng)

    def noise_std() -> float:
        fr = min(c["env_steps"] / max(args.noise_decay_steps, 1), 1.0)
        return args.noise_std + fr * (args.noise_final - args.noise_std)

    def write_resume() -> None:
        run.save_resume(training_state(args, mission, parts, env, run, buf, rng,
                                       obs=obs, state=state))

    def update() -> None:
        b = sample_batch(buf, batch_env, args.nstep, args.gamma, rng, dev)
        o, s, a = b["obs"], b["state"], b["act"]
        with torch.no_grad():
            a2 = actor_t(b["next_obs"])                       # every agent's target action
            q2 = critic_t(critic_input(b["next_obs"], b["next_state"], a2, perm)).squeeze(-1)
            y = td_target(b, q2, fail_v)
        q = critic(critic_input(o, s, a, perm)).squeeze(-1)
        loss_c = ((q - y) ** 2).mean()
        opt_c.zero_grad(set_to_none=True)
        loss_c.backward()
        nn.utils.clip_grad_norm_(critic.parameters(), args.max_grad_norm)
        opt_c.step()
        # actor: own action from μθ, the others' as stored (MADDPG's policy gradient)
        u = actor[:-1](o)                                    # pre-tanh
        loss_a = -critic(critic_input(o, s, a, perm, own_act=torch.tanh(u))).mean()
        if args.act_reg > 0:
            loss_a = loss_a + args.act_reg * (u ** 2).mean()
        opt_a.zero_grad(set_to_none=True)
        loss_a.backward()
        nn.utils.clip_grad_norm_(actor.parameters(), args.max_grad_norm)
        opt_a.step()
        soft_update(actor_t, actor, args.tau)
        soft_update(critic_t, critic, args.tau)
        c["updates"] += 1
        last.update(loss_c=float(loss_c.detach()), q=float(q.detach().mean()),
                    loss_a=float(loss_a.detach()))

    run.start()
    while run.running():
        with torch.no_grad():
            act = actor(torch.from_numpy(obs).to(dev)).cpu().numpy()
        act = np.clip(act + rng.normal(0.0, noise_std(), act.shape), -1, 1).astype(np.float32)
        obs, state, _, learning = env_step_and_learn(run, args, env, buf, obs, state, act, update)
        run.maybe_log(lambda: {"critic_loss": last["loss_c"], "q_mean": last["q"],
                               "actor_loss": last["loss_a"], "noise": round(noise_std(), 4)})
        run.maybe_eval(actor, dev, learning)
        run.maybe_checkpoint(write_resume)
    return run.finish(actor, write_resume)


ARG_FIELDS = [f.name for f in fields(Args)]
