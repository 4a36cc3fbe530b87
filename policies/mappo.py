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
  a collision / out of bounds / success is terminal (bootstrap 0, or ``fail_value``).
* **Budget and resume**: the budget is checked between rollouts (a run may pass it by
  less than ``envs × rollout`` env-steps); ``resume.pt`` is written between rollouts only,
  so ``train --resume`` continues bit for bit.

How tuned — as MCDDPG was: short runs on s3 (``--minutes 3 --threads 1``, the 2-core
machine shared with other trainings, so env-steps/s vary ±40 %), one knob at a time, read
off the periodic evaluations (200 episodes, seed 10 000). Three minutes is 0.25–0.7 M
env-steps, before any PPO setting succeeds (MCDDPG needs 2–6 M on s3; PPO is no more
sample-efficient), so the evaluations' failure mix at 3 minutes decided: the fewer
collisions / leaving the bounds, the further the policy got. Final evaluation of each run:

=====================================================  ======  =======  =====  ====  =======
run (MAPPO unless said; changes from the one above)     M st.   st./s    col.   oob   timeout
=====================================================  ======  =======  =====  ====  =======
1 lr 5e-4, 5 epochs × 4 minibatches, no fail_value      0.48   2 300    0.07   0.95  0.00
2 + fail_value                                          0.60   3 250    0.26   0.01  0.74
3 + epochs 10                                           0.25   1 500    0.69   0.00  0.31
4 epochs 3                                              0.71   3 700    0.54   0.00  0.46
5 epochs 5, lr 1e-3 (actor and value)                   0.43   2 300    0.23   0.04  0.74
6 + ent_coef 0.01 (default)                             0.55   2 800    0.28   0.01  0.72
7 IPPO, run 6's settings (default)                      0.70   3 600    0.16   0.00  0.84
8 s4 (6 UAVs, 2 targets), run 6's settings               0.32   2 000    0.84   0.16  0.00
=====================================================  ======  =======  =====  ====  =======

Success stayed 0–0.015 in every evaluation of every run (s4: 0, episodes still ending in
collisions after 46 steps on average). Read: without ``fail_value`` PPO learns to crash;
5 epochs beat 3 and 10 per wall-clock second (10 learns a little more per sample at half
the speed); lr 1e-3 reached run 2's failure mix in ~30 % fewer env-steps (one seed each:
noisy); the entropy bonus is neutral at 3 minutes (kept: MAPPO's default, σ stays ≈ 0.5).
A fair comparison with MCDDPG needs the same (longer) budget: these 3-minute runs only
rank settings, they say nothing of where PPO ends.
Untuned (the references' values): γ 0.99 (MCDDPG's), λ 0.95, clip 0.2, grad-norm 0.5,
rollout 32 × 256 envs, σ₀ = e^−0.5, value clipping off (Andrychowicz et al. 2021 found it
hurts), ValueNorm β 0.995.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

import numpy as np
import torch

from uavbridge.errors import UserError
from uavbridge.mission import Mission, load_mission
from uavbridge.policies.common import env_restore, env_snapshot, read_resume
from uavbridge.policies.nets import mlp
from uavbridge.policies.onpolicy import (
    GaussianPolicy, NoNorm, Rollout, ValueNorm, explained_variance, gae, ortho_init, ppo_update,
)
from uavbridge.policies.runlog import Run, set_threads
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import OBS_DIM


@dataclass
class Args:
    mission: str = "s3"
    """packaged mission name (s1…s5) or a YAML path (same env and reward as MCDDPG)"""
    seed: int = 0
    """training seed: torch init, action noise, minibatch order and the training envs' seed"""
    minutes: float | None = None
    """wall-clock budget (total over resumes); checked between rollouts"""
    env_steps: int | None = None
    """env-step budget (total over resumes), checked between rollouts; one env-step = one
    env advanced one step"""
    device: str = "cpu"
    """torch device for the networks and the rollout buffer (cpu, cuda)"""
    threads: int = 1
    """torch and numba CPU threads (1 on the shared 2-core machine, as for MCDDPG)"""
    actor_hidden: list[int] = field(default_factory=lambda: [256, 256])
    """actor MLP hidden sizes (MCDDPG's)"""
    critic_hidden: list[int] = field(default_factory=lambda: [256, 256])
    """value MLP hidden sizes (MCDDPG's Critic1)"""
    envs: int = 256
    """parallel training envs (MAPPO runs many: a rollout is envs × rollout env-steps)"""
    rollout: int = 32
    """env steps per rollout (each of the `envs` envs): a batch is envs × rollout × N samples"""
    epochs: int = 5
    """passes over each rollout's batch"""
    minibatches: int = 4
    """minibatches per pass"""
    lr_actor: float = 1e-3
    """actor Adam learning rate (MAPPO's MPE setting: 7e-4; tuned: 1e-3 beat 5e-4)"""
    lr_critic: float = 1e-3
    """value Adam learning rate (as the actor's)"""
    lr_anneal_steps: int = 0
    """decay both learning rates linearly to 0 over this many env-steps (0: constant); a
    fixed horizon, not the budget, so a resumed run anneals as an unsplit one"""
    gamma: float = 0.99
    """discount (MCDDPG's)"""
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
    fail_value: bool = True
    """value a failed episode's end (collision, out of bounds) as paying the step reward
    forever, r_step / (1 − γ), instead of 0 (MCDDPG's option of the same name, on in its
    s3/s4 recipes). The env's reward is unchanged; off, PPO learns to leave the bounds
    within ~12 steps (crashing beats the step penalty while success is rare)"""
    eval_every_s: float = 60.0
    """seconds of training between deterministic evaluations of the actor mean (each at the
    end of a rollout's update)"""
    eval_episodes: int = 200
    """episodes per evaluation (env seed 10_000 + seed: never used in training)"""
    checkpoint_every_s: float = 300.0
    """seconds between resume checkpoints (runs/<name>/resume.pt, always between two
    rollouts); also written at the end"""
    log_every_s: float = 10.0
    """seconds between progress.csv rows (the PPO columns are the last update's)"""
    out: str = "policies/s3.pt"
    """where to write the policy checkpoint (the best evaluation's actor mean)"""
    run_dir: str | None = None
    """log/resume folder; default runs/<mission>-<algo>-s<seed>-<UTC time>"""
    resume: str | None = None
    """a run folder to continue from (its resume.pt): same args, continued bit for bit from
    the rollout boundary it stopped at"""
    progress: bool = True
    """show a tqdm progress bar"""


def value_input(obs: torch.Tensor, state: torch.Tensor, centralized: bool) -> torch.Tensor:
    """[…, N, 81 + S] (own obs, global state) for MAPPO; [… , N, 81] (own obs) for IPPO."""
    if not centralized:
        return obs
    return torch.cat([obs, state.unsqueeze(-2).expand(*obs.shape[:-1], state.shape[-1])], -1)


def _load_resume(run: Run, args: Args, mission: Mission) -> dict:
    """``resume.pt`` of ``run``'s folder, checked against ``args`` and the mission."""
    return read_resume(args, mission, same=("mission", "seed", "envs", "rollout",
                                            "actor_hidden", "critic_hidden"))


def train(args: Args, log=print, algo: str = "mappo", centralized: bool = True) -> dict:
    """Train per ``args``; returns a summary dict (also what the CLI prints).
    ``centralized=False`` (``ippo.py``): the value net sees only the UAV's own obs."""
    if args.minutes is None and args.env_steps is None:
        raise UserError("give a budget: --minutes or --env-steps")
    for k in ("rollout", "epochs", "minibatches"):
        if getattr(args, k) < 1:
            raise UserError(f"--set {k}={getattr(args, k)}: must be ≥ 1")
    mission: Mission = load_mission(args.mission)
    dev = torch.device(args.device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise UserError("--device cuda: no CUDA device available")
    set_threads(args.threads)
    torch.manual_seed(args.seed)  # network init
    gen = torch.Generator().manual_seed(args.seed)  # action noise and minibatch order

    env = UavEnv(mission, num_envs=args.envs, seed=args.seed)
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
    fail_v = mission.rewards.step / (1.0 - args.gamma)

    run = Run(algo, args, mission, E, log=log, extra_prog_cols=(
        "pg_loss", "v_loss", "entropy", "approx_kl", "clipfrac", "explained_var", "std",
        "lr"))
    c = run.counters
    last: dict[str, float] = {}

    if args.resume:
        R = _load_resume(run, args, mission)
        policy.load_state_dict(R["policy"]); critic.load_state_dict(R["critic"])
        opt_a.load_state_dict(R["opt_a"]); opt_c.load_state_dict(R["opt_c"])
        vnorm.load_state_dict(R["vnorm"])
        env_restore(env, R["env"])
        gen.set_state(R["gen"])
        run.load_state_dict(R)
        obs, state = R["obs"].numpy().copy(), R["state"].numpy().copy()
    else:
        obs = env.reset().copy()
        state = env.state()

    def write_resume() -> None:
        run.save_resume({
            "args": asdict(args), "mission_hash": mission.content_hash,
            "policy": policy.state_dict(), "critic": critic.state_dict(),
            "opt_a": opt_a.state_dict(), "opt_c": opt_c.state_dict(),
            "vnorm": vnorm.state_dict(), "env": env_snapshot(env), "gen": gen.get_state(),
            **run.state_dict(), "obs": torch.from_numpy(obs.copy()),
            "state": torch.from_numpy(state.copy())})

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
    while run.running():
        # -- collect one rollout -----------------------------------------------------
        for t in range(T):
            o, s = torch.from_numpy(obs).to(dev), torch.from_numpy(state).to(dev)
            act, logp = policy.sample(o, gen)
            with torch.no_grad():
                v = critic(value_input(o, s, centralized)).squeeze(-1)
            nobs, rew, done, info = env.step(act.clamp(-1.0, 1.0).cpu().numpy())
            boot = np.zeros((E, N), np.float32)
            if args.fail_value:
                boot[done & (info["collision"] | info["out_of_bounds"])] = fail_v
            tr = np.flatnonzero(info["truncated"])
            if len(tr):  # timeouts: V(final_obs), the pre-step global state standing in
                boot[tr] = value(info["final_obs"][tr], state[tr]).cpu().numpy()
            buf.store(t, obs=o, state=s, act=act, logp=logp, val=v, rew=rew, done=done,
                      boot=boot)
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
        stats = ppo_update(policy, critic, opt_a, opt_c, batch, args, gen)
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
