"""MASAC baseline: soft actor-critic (Haarnoja et al. 2018, with automatic entropy tuning)
with centralized twin critics and parameter sharing; ``policies/isac.py`` is the same
learner with independent (local) critics. One file, CleanRL style: the arguments, the
squashed-Gaussian policy, its export to the shipped deterministic format, and a flat
training loop; buffer, networks, the n-step TD target and the resume plumbing come from
``replay.py``, ``nets.py``, ``critics.py`` and ``learner.py``, logging / evaluation /
selection from ``runlog.py``.

* **Actor** π: MLP 81 → 256 → 256 → 4 on one UAV's local observation → mean μ and
  log σ (clamped to [−5, 2]) of a Gaussian, squashed by tanh; one set of weights for all
  UAVs. What ships is the deterministic policy tanh(μ(o)) as an ``actor_net`` — the trunk
  and the mean half of the last layer copied (:func:`export_deterministic`): MCDDPG's
  checkpoint format, evaluated and selected by ``Run.maybe_eval`` like every learner.
* **Twin critics** Q1, Q2 and their targets (soft updates with ``tau``). MASAC: each is one
  shared-weight network evaluated per agent on MCDDPG's Critic1 input (own obs, global
  state, own action, the others' in cyclic order). ISAC: on (own obs, own action) only.
* **Critic target** ``y_i = r_i + γ (1 − term)(min_k Q'_k(x'_i) − α log π(a'_i|o'_i))``,
  a' ~ π(o') for every agent; with ``nstep``/``fail_value`` as MCDDPG's
  (``docs/mcddpg.md``; the n-step sum carries no entropy bonus for its inner steps).
* **Actor**: minimize ``α log π(a_i|o_i) − min_k Q_k(x_i)`` with a_i = π's reparametrized
  sample, the other agents' actions as stored (as in MADDPG).
* **Automatic entropy tuning**: learned log α, loss ``−log α · (log π + H̄)`` with target
  entropy H̄ = −2 per agent (−dim A); α starts at ``alpha_init``.

Recommended: ``--set nstep=5`` with the defaults (α₀ 0.1); on a mission whose env does not
price a failure (``rewards.failure_penalty``) also ``--set fail_value=true``, or the UAVs
learn to crash.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import torch
import torch.nn.functional as F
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

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


@dataclass
class Args(OffPolicyArgs):
    """MASAC's (and ISAC's) arguments: :class:`~uavbridge.policies.learner.OffPolicyArgs`
    (budget, env, network sizes, γ, τ, replay, ``nstep``, ``fail_value``, evaluation,
    output) and the entropy settings below."""

    lr_actor: float = 3e-4
    """policy Adam learning rate (SAC's usual 3e-4)"""
    lr_alpha: float = 1e-3
    """Adam learning rate of log α"""
    alpha_init: float = 0.1
    """α at the start (the step reward is −0.1: α = 1 would drown it in entropy bonus)"""
    target_entropy: float = -2.0
    """target entropy per agent (−dim A)"""


# -- the squashed Gaussian policy and its export ----------------------------------------
def gaussian_actor(hidden: list[int]) -> nn.Sequential:
    """obs → (μ, log σ) of a 2-D Gaussian; the last layer's first 2 rows give μ."""
    return mlp([OBS_DIM, *hidden, 4])


def sample_action(net: nn.Module, obs: torch.Tensor, gen: torch.Generator | None = None
                  ) -> tuple[torch.Tensor, torch.Tensor]:
    """Reparametrized a = tanh(μ + σ ε) and log π(a|o) summed over the action ([..., 2],
    [...]); ε from ``gen`` (the global torch RNG if None)."""
    mean, log_std = net(obs).chunk(2, dim=-1)
    log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
    eps = torch.randn(mean.shape, generator=gen, device=mean.device, dtype=mean.dtype)
    u = mean + log_std.exp() * eps
    # log|d tanh(u)/du| = 2 (log 2 − u − softplus(−2u)), stable for large |u|
    logp = (-0.5 * eps ** 2 - log_std - HALF_LOG_2PI
            - 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))).sum(-1)
    return torch.tanh(u), logp


def export_deterministic(net: nn.Module, det: nn.Sequential) -> nn.Sequential:
    """Load ``det`` (an ``actor_net``) with the deterministic policy tanh(μ(o)) of ``net``:
    the same trunk, the mean half of the last layer."""
    sd = net.state_dict()
    last = list(sd)[-2:]  # the last Linear's weight and bias
    det.load_state_dict({k: (v[:2] if k in last else v) for k, v in sd.items()})
    return det


def policy_losses(net: nn.Module, log_alpha: torch.Tensor, obs: torch.Tensor, q_of,
                  target_entropy: float, gen: torch.Generator | None = None
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """SAC's actor loss ``E[α log π − Q(a)]`` (``q_of(a)`` → Q per agent) and α's loss
    ``−E[log α (log π + H̄)]``; → (actor loss, α loss, log π)."""
    a, logp = sample_action(net, obs, gen)
    alpha = log_alpha.exp().detach()
    loss_pi = (alpha * logp - q_of(a)).mean()
    loss_alpha = -(log_alpha * (logp.detach() + target_entropy)).mean()
    return loss_pi, loss_alpha, logp.detach()


# -- training ------------------------------------------------------------------------------
def train(args: Args, log=print, centralized: bool = True) -> dict:
    """Train per ``args`` (``centralized=False``: ISAC); returns :meth:`Run.finish`'s summary."""
    dev, mission, rng = args.prepare()
    env = UavEnv(mission, num_envs=args.envs, seed=args.seed, **env_world(args))
    E, N, S = env.num_envs, env.num_uavs, env.state_dim
    perm = cyclic_perm(N).to(dev)
    if centralized:
        c_in = OBS_DIM + S + 2 * N

        def q_input(o, s, a, own=None):
            return critic_input(o, s, a, perm, own_act=own)
    else:
        c_in = OBS_DIM + 2

        def q_input(o, s, a, own=None):
            return torch.cat([o, a if own is None else own], dim=-1)

    actor = gaussian_actor(args.actor_hidden).to(dev)
    det = export_deterministic(actor, actor_net(args.actor_hidden).to(dev))
    critics = nn.ModuleList([mlp([c_in, *args.critic_hidden, 1]) for _ in range(2)]).to(dev)
    critics_t = nn.ModuleList([mlp([c_in, *args.critic_hidden, 1]) for _ in range(2)]).to(dev)
    critics_t.load_state_dict(critics.state_dict())
    log_alpha = torch.tensor(math.log(args.alpha_init), device=dev, requires_grad=True)
    opt_a = torch.optim.Adam(actor.parameters(), lr=args.lr_actor)
    opt_c = torch.optim.Adam(critics.parameters(), lr=args.lr_critic)
    opt_al = torch.optim.Adam([log_alpha], lr=args.lr_alpha)
    # the policy's noise has its own generator: nothing else that draws from the global
    # torch RNG (a network built for a checkpoint) can shift it, and it resumes exactly
    gen = torch.Generator(device=dev)
    gen.manual_seed(args.seed)
    buf = ReplayBuffer(max(args.buffer_size // N, 4 * E), N, OBS_DIM, S, block=E)
    batch_env = max(1, args.batch_size // N)
    fail_v = args.fail_bootstrap(mission)
    parts = {"actor": actor, "critics": critics, "critics_t": critics_t, "log_alpha": log_alpha,
             "opt_a": opt_a, "opt_c": opt_c, "opt_alpha": opt_al, "policy_rng": gen}

    algo = "masac" if centralized else "isac"
    run = Run(algo, args, mission, E, log=log,
              extra_prog_cols=("critic_loss", "q_mean", "actor_loss", "alpha", "entropy"))
    c = run.counters
    last = {"loss_c": float("nan"), "q": float("nan"), "loss_a": float("nan"),
            "ent": float("nan")}
    obs, state = start_or_resume(args, mission, parts, env, run, buf, rng)

    def write_resume() -> None:
        run.save_resume(training_state(args, mission, parts, env, run, buf, rng,
                                       obs=obs, state=state))

    def q_min(nets: nn.ModuleList, x: torch.Tensor) -> torch.Tensor:
        return torch.min(nets[0](x), nets[1](x)).squeeze(-1)

    def update() -> None:
        b = sample_batch(buf, batch_env, args.nstep, args.gamma, rng, dev)
        o, s, a = b["obs"], b["state"], b["act"]
        alpha = log_alpha.exp().detach()
        with torch.no_grad():
            a2, logp2 = sample_action(actor, b["next_obs"], gen)   # every agent's next action
            x2 = q_input(b["next_obs"], b["next_state"], a2)
            y = td_target(b, q_min(critics_t, x2) - alpha * logp2, fail_v)
        x = q_input(o, s, a)
        qs = [net(x).squeeze(-1) for net in critics]
        loss_c = sum(((q - y) ** 2).mean() for q in qs)
        opt_c.zero_grad(set_to_none=True)
        loss_c.backward()
        nn.utils.clip_grad_norm_(critics.parameters(), args.max_grad_norm)
        opt_c.step()
        # actor and α: own action from π, the others' as stored
        loss_a, loss_al, logp = policy_losses(
            actor, log_alpha, o, lambda a_pi: q_min(critics, q_input(o, s, a, own=a_pi)),
            args.target_entropy, gen)
        opt_a.zero_grad(set_to_none=True)
        loss_a.backward()
        nn.utils.clip_grad_norm_(actor.parameters(), args.max_grad_norm)
        opt_a.step()
        opt_al.zero_grad(set_to_none=True)
        loss_al.backward()
        opt_al.step()
        soft_update(critics_t, critics, args.tau)
        c["updates"] += 1
        last.update(loss_c=float(loss_c.detach()), q=float(qs[0].detach().mean()),
                    loss_a=float(loss_a.detach()), ent=float(-logp.mean()))

    run.start()
    while run.running():
        with torch.no_grad():
            act, _ = sample_action(actor, torch.from_numpy(obs).to(dev), gen)
        obs, state, _, learning = env_step_and_learn(run, args, env, buf, obs, state,
                                                  act.cpu().numpy(), update)
        run.maybe_log(lambda: {"critic_loss": last["loss_c"], "q_mean": last["q"],
                               "actor_loss": last["loss_a"],
                               "alpha": float(log_alpha.detach().exp()), "entropy": last["ent"]},
                      lambda: f"α {float(log_alpha.detach().exp()):.3f}")
        run.maybe_eval(export_deterministic(actor, det), dev, learning)
        run.maybe_checkpoint(write_resume)
    return run.finish(export_deterministic(actor, det), write_resume,
                      alpha=float(log_alpha.detach().exp()))


ARG_FIELDS = [f.name for f in fields(Args)]
