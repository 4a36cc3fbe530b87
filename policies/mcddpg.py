"""MCDDPG: multi-critic DDPG with Dynamic Difficulty Priority weights (paper Sec. III,
Eq. 7–33, Algorithm 1). One file, CleanRL style: the arguments, the two pieces with their
own unit tests (:class:`DDP`, :func:`actor_action_grad`) and a flat training loop.

* **Actor** μθ: an MLP on one UAV's local observation, shared by all UAVs, tanh output.
* **Critic1** Q_C1: a centralized per-agent MLP ``Q(o_i, s, a_i, a_{i+1}, …, a_{i−1})`` —
  own observation, the env's global state, own action first, then the other UAVs'
  actions in cyclic index order. One network (shared weights) evaluates every UAV, trained
  on that UAV's own reward. Its input is ``81 + state_dim + 2N`` wide: 116 for s3
  (3 UAVs), 177 for s5 (9 UAVs) — the critic is mission-specific (only the actor ships).
  Target networks for actor and critic, soft updates with ``tau``.
* **Critic2** Q_F: ``q_f(F(s), a)`` of ``sim/apf.py`` (Eq. 15), no parameters; we use its
  one-step form (Eq. 16 with ``step = 1``), since F is given per state. ``critic2=arima``
  and ``lstm`` replace it for the paper's Fig. 12–13 ablation (``critic2_models.py``).
* **Actor update** (Eq. 31/33): the action gradient ``g = β₁ ∇ₐQ_C1/n₁ + β₂ ∇ₐQ_F/n₂``
  back-propagated through μθ, with ``n_k`` a running mean of the per-sample norm of
  ``∇ₐQ_k`` so both critics speak on the same scale (see docs/mcddpg.md).
* **β** (Eq. 32) by :class:`DDP`, or fixed with ``--beta 0.7``; ``--beta 0`` = no Critic1
  (pure potential-field guidance), ``--beta 1`` = no Critic2 (plain MADDPG-style DDPG).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
import torch
from torch import nn

from uavbridge.errors import UserError
from uavbridge.policies.checkpoint import load_policy
from uavbridge.policies.critics import critic_input, cyclic_perm, soft_update
from uavbridge.policies.learner import (
    RESUME_SAME, OffPolicyArgs, env_step_and_learn, env_world, start_or_resume,
    training_state,
)
from uavbridge.policies.nets import ACTOR_FRAMES, actor_net, mlp
from uavbridge.policies.critic2_models import ArimaSetpoint, LstmCritic
from uavbridge.policies.replay import ReplayBuffer, sample_batch
from uavbridge.policies.runlog import Run
from uavbridge.sim.apf import q_f
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import OBS_DIM, OBS_OFF


@dataclass
class Args(OffPolicyArgs):
    """MCDDPG's arguments: :class:`~uavbridge.policies.learner.OffPolicyArgs` (budget, env,
    network sizes, the paper's Table III learning rates / γ / batch / buffer, τ, replay,
    ``nstep``, ``fail_value``, evaluation, output — shared with the off-policy baselines so
    both train alike) and what is MCDDPG's own: β and DDP, Critic2, the noise schedule."""

    beta: str = "ddp"
    """Critic1 weight β₁ (β₂ = 1 − β₁): 'ddp' (Eq. 32) or a fixed number in [0, 1]"""
    noise_std: float = 0.3
    """Gaussian exploration noise on each action component at the start"""
    noise_final: float = 0.1
    """noise std after noise_decay_steps env-steps (linear decay)"""
    noise_decay_steps: int = 5_000_000
    """env-steps over which the noise decays"""
    critic2: str = "velocity"
    """Critic2's form (every shipped policy: ``velocity``). ``eq15``: the paper's ``q_F = −|F|(1 − cos χ)``, which scores only the
    action's direction (its gradient is orthogonal to a: the speed |a| is Critic1's alone).
    ``velocity``: ``q_F = −‖a − F/max(|F|, 1)‖²``, the action's distance to the field's own
    velocity setpoint (the apf expert's action): direction and speed, and every sample
    weighs the same, where eq15's gradient is dominated by the large |F| next to obstacles.
    The paper's Fig. 12–13 ablation (policies/critic2_models.py): ``arima``, the velocity
    form on an ARIMA forecast of the nearest target instead of the field; ``lstm``, a
    second learned critic, recurrent over the UAV's last ``c2_window`` observations"""
    c2_window: int = 4
    """``lstm``: observations in the recurrent critic's window"""
    c2_lstm_hidden: int = 64
    """``lstm``: LSTM hidden size (its MLP head is ``critic_hidden``)"""
    arima_p: int = 3
    """``arima``: autoregressive order p of ARIMA(p, 1, 0)"""
    arima_forget: float = 0.999
    """``arima``: forgetting factor of the online least squares, per env step"""
    arima_horizon: int = 40
    """``arima``: the longest forecast, in env steps (a UAV aims where the target will
    be when it gets there at full speed, at most this far ahead)"""
    actor_frame: str = "world"
    """``world``: the actor reads the observation as it is; ``body``: it reads every relative
    vector turned into the UAV's own frame and answers in it (``BodyFrameActor`` in
    policies/nets.py; the checkpoint records which)"""
    c2_obstacle_weight: float = 0.0
    """``velocity`` form only: a sample whose nearest obstacle is closer than
    ``c2_obstacle_range`` weighs up to ``1 + c2_obstacle_weight`` (linearly in the gap).
    The velocity form weighs every sample alike, so the few near an obstacle — where the
    field's steering is precise and a miss ends the episode — teach little"""
    c2_obstacle_range: float = 0.25
    """surface gap (/ L, the observation's ``obstacle0.gap``) where that weight starts"""
    beta_min: float = 0.05
    """DDP clips β₁ to [beta_min, 1 − beta_min]"""
    beta_warmup: int = 2_000_000
    """DDP mode only: β₁ ramps linearly from 0 to the DDP value over these env-steps
    (Critic2 first, as the paper's Sec. III-C asks; an untrained Critic1 otherwise
    steers into the walls — ending an episode early is cheaper than the step penalty)"""
    beta_floor: float = 0.0
    """DDP mode only: β₁ never below this after the warm-up (the paper's Sec. III-C: Critic2
    leads the approach, Critic1 the formation; DDP alone swings β₁ back toward Critic2,
    whose slow formation phase then raises the step cost)"""
    beta_cap: float = 1.0
    """DDP mode only: β₁ never above this. DDP gives the weight to the critic whose loss
    gradient changes most — on s4 that is a Critic1 still far from right, and the actor,
    no longer held by the field, collides"""
    beta_cap_final: float | None = None
    """DDP mode only: if set, the cap rises linearly from ``beta_cap`` to this between the
    budget fractions ``cap_ramp`` (a Critic1 trained for a while can be given more say;
    on s4 the capped policy inherits the field's slow formation phase)"""
    beta_floor_final: float | None = None
    """DDP mode only: if set, the floor rises linearly from ``beta_floor`` to this over the
    same ``cap_ramp`` (where DDP keeps the field's weight high late in training, a Critic1
    trained for a while is made to take over)"""
    cap_ramp: list[float] = field(default_factory=lambda: [0.5, 0.9])
    """budget fractions (of --minutes or --env-steps, whichever is further along) where the
    rise of the cap to ``beta_cap_final`` (and of the floor to ``beta_floor_final``) starts
    and ends"""
    lr_final: float = 1.0
    """both learning rates fall linearly to this fraction of their value at the budget's
    end (1 = constant, the paper's setting): the late, noisy evaluations settle"""
    ddp_fast: float = 0.05
    """DDP: EMA rate of the fast average of each loss-gradient norm"""
    ddp_slow: float = 0.005
    """DDP: EMA rate of the slow average of each loss-gradient norm"""
    ddp_smooth: float = 0.01
    """DDP: EMA rate applied to β itself"""
    scale_ema: float = 0.01
    """EMA rate of the per-critic action-gradient norms n₁, n₂ that equalize their scale"""
    init_actor: str | None = None
    """a policy checkpoint (of this mission, same actor sizes and frame) whose actor starts
    the actor and its target (fine-tuning in another world); the critics start fresh"""
    actor_starts: int = 0
    """env-steps before the actor's first update: the critics learn the value of the actor
    as it is first (fine-tuning from ``init_actor``, whose fresh critics would otherwise
    steer a good actor by a random gradient)"""
    anchor: float = 0.0
    """with ``init_actor``: the actor's loss adds ``anchor · ‖π(o) − π₀(o)‖²`` toward the
    starting actor π₀ (a behaviour-regularized update as TD3+BC's, Fujimoto & Gu 2021, with
    the starting policy in place of the data's). A fresh Critic1's action gradient on a
    six-UAV world is wrong often enough that an unheld fine-tune collapses within a few
    hundred thousand env-steps; the anchor keeps each step inside the region where the
    starting policy still flies. The critics' action gradients are scaled to norm ≈ 1, so
    ``anchor = a`` lets an action stray about 1/(2a) from π₀'s"""

    def check(self) -> None:
        self.beta_value()
        if self.critic2 not in CRITIC2_CHOICES:
            raise UserError(f"--set critic2={self.critic2}: choose one of "
                            f"{', '.join(CRITIC2_CHOICES)}")
        if self.c2_window < 1 or self.c2_lstm_hidden < 1 or self.arima_p < 1 \
                or self.arima_horizon < 1 or not 0.0 < self.arima_forget <= 1.0:
            raise UserError("--set c2_window, c2_lstm_hidden, arima_p, arima_horizon must be "
                            "≥ 1 and arima_forget in (0, 1]")
        if not 0.0 <= self.beta_floor <= self.beta_cap <= 1.0:
            raise UserError(f"--set beta_floor={self.beta_floor} beta_cap={self.beta_cap}: "
                            "need 0 ≤ beta_floor ≤ beta_cap ≤ 1")
        if self.beta_cap_final is not None and not self.beta_floor <= self.beta_cap_final <= 1:
            raise UserError(f"--set beta_cap_final={self.beta_cap_final}: need beta_floor ≤ it "
                            "≤ 1")
        top = self.beta_cap if self.beta_cap_final is None else self.beta_cap_final
        if self.beta_floor_final is not None and not self.beta_floor <= self.beta_floor_final \
                <= top:
            raise UserError(f"--set beta_floor_final={self.beta_floor_final}: need beta_floor ≤ "
                            f"it ≤ the final cap ({top})")
        if len(self.cap_ramp) != 2 or not 0.0 <= self.cap_ramp[0] < self.cap_ramp[1] <= 1.0:
            raise UserError(f"--set cap_ramp={self.cap_ramp}: need two fractions 0 ≤ a < b ≤ 1")
        if not 0.0 < self.lr_final <= 1.0:
            raise UserError(f"--set lr_final={self.lr_final}: need 0 < lr_final ≤ 1")
        if self.c2_obstacle_weight < 0 or self.c2_obstacle_range <= 0:
            raise UserError("--set c2_obstacle_weight must be ≥ 0 and c2_obstacle_range > 0")
        if self.c2_obstacle_weight > 0 and self.critic2 != "velocity":
            raise UserError("--set c2_obstacle_weight: only with --set critic2=velocity")
        if self.anchor < 0 or (self.anchor > 0 and not self.init_actor):
            raise UserError(f"--set anchor={self.anchor}: must be ≥ 0, and needs "
                            "--set init_actor")
        if self.actor_starts < 0:
            raise UserError(f"--set actor_starts={self.actor_starts}: must be ≥ 0")
        if self.actor_frame not in ACTOR_FRAMES:
            raise UserError(f"--set actor_frame={self.actor_frame}: must be one of "
                            f"{', '.join(ACTOR_FRAMES)}")
        super().check()

    def beta_value(self) -> float | None:
        """β₁ fixed, or None for DDP."""
        if self.beta == "ddp":
            return None
        try:
            b = float(self.beta)
        except ValueError:
            raise UserError(f"--beta must be 'ddp' or a number in [0, 1], got '{self.beta}'"
                            ) from None
        if not 0.0 <= b <= 1.0:
            raise UserError(f"--beta must be in [0, 1], got {b}")
        return b


# -- the Dynamic Difficulty Priority weights (Eq. 32) -----------------------------------
class DDP:
    """β_i ∝ how much critic i's loss gradient is *changing*, Eq. 32.

    Each update supplies the gradient norm of each critic's error function: Critic1's
    ``G₁ = ‖∇_w L₁‖`` (TD loss w.r.t. its weights), Critic2's ``G₂ = E‖∇ₐ L₂‖`` with
    ``L₂ = −Q_F`` (its only free variable is the action). Two EMAs of each — fast ``f_i``
    and slow ``s_i`` — give its relative change ``c_i = |f_i − s_i| / s_i`` (dimensionless,
    so the two critics are comparable although their losses are not). Then

        β₁* = c₁ / (c₁ + c₂),  clipped to [β_min, 1 − β_min],   β₁ ← β₁ + κ (β₁* − β₁)

    and β₂ = 1 − β₁ (Eq. 8). Before any change is measurable β₁ stays at 0.5.
    """

    def __init__(self, fast: float = 0.05, slow: float = 0.005, smooth: float = 0.01,
                 beta_min: float = 0.05, eps: float = 1e-12):
        self.fast, self.slow, self.smooth, self.beta_min, self.eps = fast, slow, smooth, \
            beta_min, eps
        self.f = [0.0, 0.0]
        self.s = [0.0, 0.0]
        self.c = [0.0, 0.0]
        self.beta1 = 0.5
        self.n = 0

    def update(self, g1: float, g2: float) -> float:
        g = (float(g1), float(g2))
        if not all(math.isfinite(x) for x in g):
            return self.beta1
        if self.n == 0:
            self.f, self.s = list(g), list(g)
        else:
            for i in range(2):
                self.f[i] += self.fast * (g[i] - self.f[i])
                self.s[i] += self.slow * (g[i] - self.s[i])
        self.n += 1
        self.c = [abs(self.f[i] - self.s[i]) / (abs(self.s[i]) + self.eps) for i in range(2)]
        tot = self.c[0] + self.c[1]
        target = 0.5 if tot <= self.eps else self.c[0] / tot
        target = min(max(target, self.beta_min), 1.0 - self.beta_min)
        self.beta1 += self.smooth * (target - self.beta1)
        return self.beta1

    def state_dict(self) -> dict:
        return {"f": list(self.f), "s": list(self.s), "c": list(self.c), "beta1": self.beta1,
                "n": self.n}

    def load_state_dict(self, d: dict) -> None:
        self.f, self.s, self.c = list(d["f"]), list(d["s"]), list(d["c"])
        self.beta1, self.n = float(d["beta1"]), int(d["n"])


# -- critic input and the combined action gradient -------------------------------------
def q_f_velocity(force: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Critic2, ``velocity`` form: ``−‖a − F/max(|F|, 1)‖²`` (see ``Args.critic2``)."""
    want = force / force.norm(dim=-1, keepdim=True).clamp(min=1.0)
    return -((action - want) ** 2).sum(-1)


CRITIC2 = {"eq15": q_f, "velocity": q_f_velocity}
"""The field forms: functions of the stored force and the action."""
CRITIC2_CHOICES = (*CRITIC2, "arima", "lstm")

_GAP, _PRESENT = OBS_OFF + 3, OBS_OFF  # obstacle slot 0 (the nearest): gap, present


def obstacle_weight(obs: torch.Tensor, weight: float, reach: float) -> torch.Tensor:
    """Per-sample Critic2 weight ``1 + weight · clip(1 − gap/reach, 0, 1)`` ([..., N])."""
    near = (1.0 - obs[..., _GAP] / reach).clamp(0.0, 1.0) * obs[..., _PRESENT]
    return 1.0 + weight * near


def actor_action_grad(g1: torch.Tensor | None, g2: torch.Tensor | None, beta1: float,
                      n1: float, n2: float) -> torch.Tensor:
    """Eq. 33's bracket: ``β₁ ∇ₐQ_C1 / n₁ + β₂ ∇ₐQ_F / n₂`` (a missing critic counts 0)."""
    parts = []
    if g1 is not None and beta1 > 0:
        parts.append(beta1 * g1 / max(n1, 1e-8))
    if g2 is not None and beta1 < 1:
        parts.append((1.0 - beta1) * g2 / max(n2, 1e-8))
    return sum(parts)


def _ema(old: float | None, new: float, rate: float) -> float:
    return new if old is None else old + rate * (new - old)


# -- training ------------------------------------------------------------------------------
def train(args: Args, log=print) -> dict:
    """Train per ``args``; returns a summary dict (also what the CLI prints)."""
    dev, mission, rng = args.prepare()
    beta_fixed = args.beta_value()
    critic2 = CRITIC2.get(args.critic2, q_f_velocity)  # arima: on its own setpoint

    use_c2 = beta_fixed is None or beta_fixed < 1
    env = UavEnv(mission, num_envs=args.envs, seed=args.seed,
                 with_force=use_c2 and args.critic2 in CRITIC2, **env_world(args))
    E, N, S = env.num_envs, env.num_uavs, env.state_dim
    perm = cyclic_perm(N).to(dev)
    use_c1 = beta_fixed is None or beta_fixed > 0

    actor = actor_net(args.actor_hidden, args.actor_frame).to(dev)
    anchor = None
    if args.init_actor:
        init, meta = load_policy(args.init_actor, mission)
        if meta["actor_layers"][1:-1] != list(args.actor_hidden) or meta.get(
                "actor_frame", "world") != args.actor_frame:
            raise UserError(f"{args.init_actor}: its actor ({meta['actor_layers']}, "
                            f"{meta.get('actor_frame', 'world')} frame) is not this run's")
        if not args.resume:
            actor.load_state_dict(init.state_dict())
        if args.anchor > 0:  # frozen π₀, kept across a resume
            anchor = init.to(dev).requires_grad_(False)
    actor_t = actor_net(args.actor_hidden, args.actor_frame).to(dev)
    actor_t.load_state_dict(actor.state_dict())
    c_in = OBS_DIM + S + 2 * N
    critic = mlp([c_in, *args.critic_hidden, 1]).to(dev)
    critic_t = mlp([c_in, *args.critic_hidden, 1]).to(dev)
    critic_t.load_state_dict(critic.state_dict())
    opt_a = torch.optim.Adam(actor.parameters(), lr=args.lr_actor)
    opt_c = torch.optim.Adam(critic.parameters(), lr=args.lr_critic)
    ddp = DDP(args.ddp_fast, args.ddp_slow, args.ddp_smooth, args.beta_min)
    buf = ReplayBuffer(max(args.buffer_size // N, 4 * E), N, OBS_DIM, S, block=E)
    batch_env = max(1, args.batch_size // N)
    fail_v = args.fail_bootstrap(mission)

    run = Run("mcddpg", args, mission, E, tag=str(args.beta), log=log,
              extra_prog_cols=("beta1", "ddp_beta1", "critic_loss", "q_mean", "grad_c1",
                               "grad_c2", "noise", "c2_loss"))
    c = run.counters  # mcddpg's own running values ride along in the resume state
    c.update({"upd_acc": 0.0, "n1": None, "n2": None})
    last = {"loss_c": float("nan"), "q": float("nan"), "g1": float("nan"),
            "g2": float("nan")}

    parts = {"actor": actor, "actor_t": actor_t, "critic": critic, "critic_t": critic_t,
             "opt_a": opt_a, "opt_c": opt_c, "ddp": ddp}
    arima = lstm = None
    if use_c2 and args.critic2 == "arima":
        arima = parts["arima"] = ArimaSetpoint(mission, E, args.arima_p, args.arima_forget,
                                               args.arima_horizon)
    if use_c2 and args.critic2 == "lstm":
        lstm = LstmCritic(actor_t, args.c2_window, args.c2_lstm_hidden, args.critic_hidden,
                          args.lr_critic, OBS_DIM, dev)
        parts.update(lstm.parts())

    def c2_force() -> np.ndarray:
        """What Critic2 reads for the env's current state (the field, or the forecast)."""
        return arima.observe(env) if arima is not None else env.force.copy()

    obs, state, force = start_or_resume(args, mission, parts, env, run, buf, rng,
                                        same=(*RESUME_SAME, "beta", "critic2"),
                                        extra={"force": c2_force})

    def cur_beta() -> float:
        if beta_fixed is not None:
            return beta_fixed
        ramp = min(1.0, c["env_steps"] / max(args.beta_warmup, 1))
        a, b = args.cap_ramp
        w = min(max((run.fraction() - a) / (b - a), 0.0), 1.0)
        cap, floor = args.beta_cap, args.beta_floor
        if args.beta_cap_final is not None:
            cap += w * (args.beta_cap_final - args.beta_cap)
        if args.beta_floor_final is not None:
            floor += w * (args.beta_floor_final - args.beta_floor)
        return ramp * min(max(ddp.beta1, floor), cap)

    def set_lr() -> None:
        if args.lr_final < 1.0:
            f = 1.0 - run.fraction() * (1.0 - args.lr_final)
            for opt, lr in ((opt_a, args.lr_actor), (opt_c, args.lr_critic)):
                for g in opt.param_groups:
                    g["lr"] = lr * f

    def noise_std() -> float:
        fr = min(c["env_steps"] / max(args.noise_decay_steps, 1), 1.0)
        return args.noise_std + fr * (args.noise_final - args.noise_std)

    def write_resume() -> None:
        run.save_resume(training_state(args, mission, parts, env, run, buf, rng, obs=obs,
                                       state=state, force=force))

    def update() -> None:
        b = sample_batch(buf, batch_env, args.nstep, args.gamma, rng, dev)
        disc = b["disc"][:, None]
        o, s, a, r = b["obs"], b["state"], b["act"], b["rew"]
        if lstm is not None:
            win, win_next = lstm.windows(buf, b)
            last["g2"], win_h = lstm.update(b, win, win_next,
                                            fail_v if args.fail_value else None, args.tau,
                                            args.max_grad_norm)
        if use_c1:
            with torch.no_grad():
                a2 = actor_t(b["next_obs"])
                qt = critic_t(critic_input(b["next_obs"], b["next_state"], a2, perm)).squeeze(-1)
                y = r + disc * (1.0 - b["term"])[:, None] * qt
                if fail_v is not None:
                    y = y + disc * fail_v * b["fail"][:, None]
            q = critic(critic_input(o, s, a, perm)).squeeze(-1)
            loss_c = ((q - y) ** 2).mean()
            opt_c.zero_grad(set_to_none=True)
            loss_c.backward()
            g_c = float(nn.utils.clip_grad_norm_(critic.parameters(), args.max_grad_norm))
            opt_c.step()
            last["loss_c"], last["q"], last["g1"] = float(loss_c.detach()), float(q.detach().mean()), g_c
        if c["env_steps"] < args.actor_starts:
            if use_c1:
                soft_update(critic_t, critic, args.tau)
            c["updates"] += 1
            return
        # actor: per-sample action gradients of both critics, combined per Eq. 33
        a_pi = actor(o)
        a_leaf = a_pi.detach().requires_grad_(True)
        g1 = g2 = None
        if use_c1:
            q1 = critic(critic_input(o, s, a_pi.detach(), perm, own_act=a_leaf)).squeeze(-1)
            (g1,) = torch.autograd.grad(q1.sum(), a_leaf)
            c["n1"] = _ema(c["n1"], float(g1.norm(dim=-1).mean()), args.scale_ema)
        if use_c2:
            qf = lstm.q(win_h, a_leaf) if lstm is not None else critic2(b["force"], a_leaf)
            if args.c2_obstacle_weight > 0:
                qf = qf * obstacle_weight(o, args.c2_obstacle_weight, args.c2_obstacle_range)
            (g2,) = torch.autograd.grad(qf.sum(), a_leaf)
            n2_now = float(g2.norm(dim=-1).mean())
            c["n2"] = _ema(c["n2"], n2_now, args.scale_ema)
            if lstm is None:  # a learned Critic2's G₂ is its TD loss's, as Critic1's
                last["g2"] = n2_now
        if beta_fixed is None:
            ddp.update(last["g1"], last["g2"])
        g = actor_action_grad(g1, g2, cur_beta(), c["n1"] or 1.0, c["n2"] or 1.0)
        loss_a = -(a_pi * g.detach()).sum(-1).mean()
        if anchor is not None:
            with torch.no_grad():
                a0 = anchor(o)
            loss_a = loss_a + args.anchor * ((a_pi - a0) ** 2).sum(-1).mean()
        opt_a.zero_grad(set_to_none=True)
        loss_a.backward()
        nn.utils.clip_grad_norm_(actor.parameters(), args.max_grad_norm)
        opt_a.step()
        soft_update(actor_t, actor, args.tau)
        if use_c1:
            soft_update(critic_t, critic, args.tau)
        c["updates"] += 1

    run.start()
    actor.train()
    while run.running():
        with torch.no_grad():
            act = actor(torch.from_numpy(obs).to(dev)).cpu().numpy()
        act = np.clip(act + rng.normal(0.0, noise_std(), act.shape), -1.0, 1.0).astype(np.float32)
        obs, state, info, learning = env_step_and_learn(run, args, env, buf, obs, state, act,
                                                        update, before_updates=set_lr,
                                                        force=force)
        force = c2_force()
        run.maybe_log(lambda: {
            "beta1": round(cur_beta(), 5), "ddp_beta1": round(ddp.beta1, 5),
            "critic_loss": last["loss_c"], "q_mean": last["q"], "grad_c1": last["g1"],
            "grad_c2": last["g2"], "noise": round(noise_std(), 4),
            "c2_loss": lstm.loss if lstm is not None else float("nan")},
            lambda: f"β₁ {cur_beta():.2f}")
        run.maybe_eval(actor, dev, learning, beta1=cur_beta())
        run.maybe_checkpoint(write_resume)
    return run.finish(actor, write_resume, beta1=cur_beta())

ARG_FIELDS = [f.name for f in fields(Args)]
