"""MAPPO: PPO with a centralized value function and one actor shared by every UAV (Yu et
al. 2022, "The Surprising Effectiveness of PPO in Cooperative Multi-Agent Games"). A
baseline for MCDDPG on the same env, reward, observation and network sizes. One file,
CleanRL style: the arguments, the value net's input and a flat loop; the rollout buffer,
GAE, ValueNorm and the PPO update step are in ``onpolicy.py`` (shared with ``ippo.py``,
which is this loop with a decentralized value net V(o_i)).

* **Actor** (shared by all UAVs): ``N(actor_net(o_i), σ²)`` with a learned,
  state-independent log σ. The env flies ``clip(a, −1, 1)``; the log-prob is the unclipped
  sample's. The shipped checkpoint is the mean, 81 → 256 → 256 → 2 tanh, MCDDPG's format.
* **Value** V(o_i, s) per UAV: own observation + the env's global state (MAPPO's
  agent-specific global state), one network for all UAVs, trained on that UAV's own reward
  (as MCDDPG's Critic1). Its input is ``81 + state_dim`` wide: 113 for s3 (3 UAVs), 136 for
  s4 (6), 159 for s5 (9): it grows with N like Critic1's (only the actor ships).
* **Rollouts**: ``envs`` parallel envs × ``rollout`` steps, GAE(λ) per UAV, advantages
  normalized over the batch, value targets normalized by :class:`ValueNorm`, clipped
  surrogate, optional value clipping, entropy bonus, grad-norm clipping, ``epochs`` ×
  ``minibatches`` updates per rollout, optional linear learning-rate decay.
* **Episode ends**: a timeout is bootstrapped with V(final_obs, s) — the env exposes no
  final global state, so the pre-step state ``s_t`` stands in (as in mcddpg.py's replay);
  a collision / out of bounds / success is terminal (bootstrap 0, or ``fail_value``
  on a mission whose env does not price a failure itself).
* **Budget and resume**: the budget is checked between rollouts (a run may pass it by
  less than ``envs × rollout`` env-steps); ``resume.pt`` is written between rollouts only,
  so ``train --resume`` continues bit for bit.

Defaults: the references' (MAPPO, CleanRL) except ``lr`` 1e-3 and 5 epochs, chosen by short
s3 runs. PPO learns to crash where crashing pays: s1–s5 price a failure in the env
(``rewards.failure_penalty``), which ``fail_value`` did before.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch

from uavbridge.errors import UserError
from uavbridge.policies.learner import LearnerArgs, env_world, start_or_resume, training_state
from uavbridge.policies.nets import mlp
from uavbridge.policies.onpolicy import (
    GaussianPolicy, NoNorm, Rollout, ValueNorm, explained_variance, gae, ortho_init, ppo_update,
)
from uavbridge.policies.runlog import Run
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import OBS_DIM


@dataclass
class Args(LearnerArgs):
    """MAPPO's (and IPPO's) arguments: :class:`~uavbridge.policies.learner.LearnerArgs`
    (budgets are checked between rollouts; the rollout buffer lives on ``device``;
    ``seed`` also orders the minibatches) and PPO's own below."""

    rollout: int = 32
    """env steps per rollout (each of the `envs` envs): a batch is envs × rollout × N samples"""
    epochs: int = 5
    """passes over each rollout's batch"""
    minibatches: int = 4
    """minibatches per pass"""
    lr_anneal_steps: int = 0
    """decay both learning rates linearly to 0 over this many env-steps (0: constant); a
    fixed horizon, not the budget, so a resumed run anneals as an unsplit one"""
    gae_lambda: float = 0.95
    """GAE λ"""
    clip: float = 0.2
    """PPO ratio clip ε (also the value clip, as MAPPO)"""
    clip_vloss: bool = False
    """clip the value update around the rollout's values (MAPPO: on; CleanRL: on)"""
    ent_coef: float = 0.01
    """entropy bonus weight (MAPPO MPE: 0.01; CleanRL continuous: 0): keeps σ ≈ 0.5 where
    0 lets it fall to 0.4 in 3 minutes, for finding the formation later"""
    log_std_init: float = -0.5
    """initial log σ of the action noise (σ ≈ 0.61; the action box is [−1, 1])"""
    max_grad_norm: float = 0.5
    """gradient-norm clip of actor and value parameters"""
    target_kl: float | None = None
    """stop a rollout's epochs once a minibatch's approximate KL exceeds this (None: never)"""
    value_norm: bool = True
    """normalize value targets by the running return statistics (MAPPO's ValueNorm)"""
    value_norm_beta: float = 0.995
    """ValueNorm's EMA factor, updated once per rollout"""
    adv_norm: bool = True
    """normalize advantages over each rollout's batch"""
    ortho_init: bool = True
    """orthogonal init (gain √2; actor output 0.01, value output 1), as CleanRL and MAPPO"""

    def check(self) -> None:
        for k in ("rollout", "epochs", "minibatches"):
            if getattr(self, k) < 1:
                raise UserError(f"--set {k}={getattr(self, k)}: must be ≥ 1")
        super().check()


def value_input(obs: torch.Tensor, state: torch.Tensor, centralized: bool) -> torch.Tensor:
    """[…, N, 81 + S] (own obs, global state) for MAPPO; [… , N, 81] (own obs) for IPPO."""
    if not centralized:
        return obs
    return torch.cat([obs, state.unsqueeze(-2).expand(*obs.shape[:-1], state.shape[-1])], -1)


RESUME_SAME = ("mission", "seed", "envs", "rollout", "actor_hidden", "critic_hidden")
"""Arguments a resumed on-policy run must share with the run it continues."""


def train(args: Args, log=print, algo: str = "mappo", centralized: bool = True,
          prior=None) -> dict:
    """Train per ``args``; returns a summary dict (also what the CLI prints).
    ``centralized=False`` (``ippo.py``): the value net sees only the UAV's own obs.
    ``prior`` (``mappo_shaped.py``, ``mappo_bc.py``): the potential field's help, an object
    with ``worst_bonus`` (the lowest per-step bonus, so a failure's value stays below
    surviving), ``bonus(act, force, env_steps)`` → [E, N] added to the reward PPO learns
    from (None: none) and ``warm_start(policy, env, run, device, obs, state)`` → (obs,
    state), run before the first rollout (None: none), and ``hold_actor(updates)``: True
    while only the value net may learn. With a ``bonus`` the env computes the field
    (``with_force``)."""
    dev, mission, _ = args.prepare()  # torch seeded: network init
    gen = torch.Generator().manual_seed(args.seed)  # action noise and minibatch order

    bonus = getattr(prior, "bonus", None)
    env = UavEnv(mission, num_envs=args.envs, seed=args.seed, with_force=bonus is not None,
                 **env_world(args))
    E, N, S, T = env.num_envs, env.num_uavs, env.state_dim, args.rollout
    policy = GaussianPolicy(args.actor_hidden, args.log_std_init)
    critic = mlp([OBS_DIM + (S if centralized else 0), *args.critic_hidden, 1])
    if args.ortho_init:
        ortho_init(policy.mean, 0.01)
        ortho_init(critic, 1.0)
    policy.to(dev)
    critic.to(dev)
    opt_a = torch.optim.Adam(policy.parameters(), lr=args.lr_actor, eps=1e-5)
    opt_c = torch.optim.Adam(critic.parameters(), lr=args.lr_critic, eps=1e-5)
    vnorm = ValueNorm(args.value_norm_beta) if args.value_norm else NoNorm()
    buf = Rollout(T, E, N, OBS_DIM, S, dev)
    fail_v = args.fail_bootstrap(mission)
    if prior is not None and prior.worst_bonus:
        # the env's failure price covers the step cost only: the worst shaped bonus (≤ 0)
        # of the escaped steps is priced too, so crashing never beats flying on
        fail_v = (fail_v or 0.0) + prior.worst_bonus / (1.0 - args.gamma)

    run = Run(algo, args, mission, E, log=log, extra_prog_cols=(
        "pg_loss", "v_loss", "entropy", "approx_kl", "clipfrac", "explained_var", "std",
        "lr"))
    c = run.counters
    last: dict[str, float] = {}

    parts = {"policy": policy, "critic": critic, "opt_a": opt_a, "opt_c": opt_c,
             "vnorm": vnorm, "gen": gen}
    obs, state = start_or_resume(args, mission, parts, env, run, same=RESUME_SAME)

    def write_resume() -> None:
        run.save_resume(training_state(args, mission, parts, env, run, obs=obs, state=state))

    def lr_frac() -> float:
        if args.lr_anneal_steps <= 0:
            return 1.0
        return max(0.0, 1.0 - c["env_steps"] / args.lr_anneal_steps)

    @torch.no_grad()
    def value(o: np.ndarray | torch.Tensor, s: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Denormalized V for obs [B, N, O] and state [B, S]."""
        o, s = torch.as_tensor(o, device=dev), torch.as_tensor(s, device=dev)
        return vnorm.denormalize(critic(value_input(o, s, centralized)).squeeze(-1))

    run.start()
    if getattr(prior, "warm_start", None):
        obs, state = prior.warm_start(policy, env, run, dev, obs, state)
    while run.running():
        # -- collect one rollout -----------------------------------------------------
        for t in range(T):
            o, s = torch.from_numpy(obs).to(dev), torch.from_numpy(state).to(dev)
            act, logp = policy.sample(o, gen)
            with torch.no_grad():
                v = critic(value_input(o, s, centralized)).squeeze(-1)
            fly = act.clamp(-1.0, 1.0).cpu().numpy()
            extra = 0.0 if bonus is None else bonus(fly, env.force, c["env_steps"])
            nobs, rew, done, info = env.step(fly)
            boot = np.zeros((E, N), np.float32)
            if fail_v is not None:
                boot[done & ~info["truncated"] & ~info["success"]] = fail_v
            tr = np.flatnonzero(info["truncated"])
            if len(tr):  # timeouts: V(final_obs), the pre-step global state standing in
                boot[tr] = value(info["final_obs"][tr], state[tr]).cpu().numpy()
            buf.store(t, obs=o, state=s, act=act, logp=logp, val=v, rew=rew + extra,
                      done=done, boot=boot)
            c["episodes"] += run.stats.record(rew, done, info)
            obs, state = nobs.copy(), env.state()
            run.advance(E)
            run.maybe_log(lambda: dict(last))

        # -- advantages, returns, and the PPO update ---------------------------------
        val = vnorm.denormalize(buf.val)
        adv = gae(buf.rew, val, value(obs, state), buf.done[..., None], buf.boot,
                  args.gamma, args.gae_lambda)
        ret = adv + val
        vnorm.update(ret)
        flat = lambda x: x.reshape(T * E * N, *x.shape[3:])  # noqa: E731
        batch = {"obs": flat(buf.obs), "act": flat(buf.act), "logp": flat(buf.logp),
                 "vin": flat(value_input(buf.obs, buf.state, centralized)),
                 "val": flat(buf.val), "target": flat(vnorm.normalize(ret)), "adv": flat(adv)}
        if args.adv_norm:
            batch["adv"] = (batch["adv"] - batch["adv"].mean()) / (batch["adv"].std() + 1e-8)
        for opt, lr in ((opt_a, args.lr_actor), (opt_c, args.lr_critic)):
            for g in opt.param_groups:
                g["lr"] = lr * lr_frac()
        hold = prior is not None and prior.hold_actor(c["updates"])
        stats = ppo_update(policy, critic, opt_a, opt_c, batch, args, gen, update_actor=not hold)
        c["updates"] += 1
        run.advance(0)
        last.update({k: round(v, 6) for k, v in stats.items()})
        last.update({"explained_var": round(explained_variance(val, ret), 4),
                     "std": round(float(policy.log_std.detach().exp().mean()), 4),
                     "lr": args.lr_actor * lr_frac()})
        run.maybe_eval(policy.mean, dev, learning=True)
        run.maybe_checkpoint(write_resume)
    return run.finish(policy.mean, write_resume)


ARG_FIELDS = [f.name for f in fields(Args)]
