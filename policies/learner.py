"""The plumbing every learner (MCDDPG, MADDPG, MASAC, ISAC, MAPPO, IPPO) shares, so each
algorithm file keeps only its networks, exploration and update rule: the common arguments
and the prologue (:meth:`LearnerArgs.prepare`), stepping the env and storing the step, the
learning gate, and exact resume (:func:`start_or_resume`, :func:`training_state`).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from uavbridge.errors import CheckpointError, UserError
from uavbridge.mission import Mission, load_mission
from uavbridge.policies.replay import ReplayBuffer
from uavbridge.policies.snapshot import env_restore, env_snapshot


def set_threads(n: int) -> None:
    """torch and the env's numba kernels on the same thread count (no oversubscription)."""
    torch.set_num_threads(max(1, n))
    torch.set_flush_denormal(True)  # denormals make CPU matmuls crawl
    try:
        import numba
        numba.set_num_threads(max(1, min(n, numba.config.NUMBA_NUM_THREADS)))
    except (ImportError, ValueError):
        pass


# -- arguments and the prologue ---------------------------------------------------------
def env_world(args) -> dict:
    """The ``UavEnv`` / ``evaluate`` keywords of the world a run trains and evaluates in."""
    return {"fidelity": args.fidelity, "nominal": args.nominal, "shield": args.shield,
            "lead": args.lead, "speed": args.speed}


@dataclass
class LearnerArgs:
    """The arguments every learner has (``policies/algos.py``), with MCDDPG's defaults
    (``policies/mcddpg.py`` documents where they come from). Each learner's ``Args``
    extends it; a training recipe (``policies/recipes.yaml``) sets any of them."""

    mission: str = "s3"
    """packaged mission name (s1…s5, p3…p5) or a YAML path"""
    seed: int = 0
    """training seed: torch init, exploration, replay sampling / minibatch order and the
    training envs' seed"""
    envs: int = 256
    """parallel training envs"""
    fidelity: str = "real"
    """the env's vehicle: ``real`` (the realistic response, wind and sensors, randomized
    per episode; ``sim/env_vehicle.py``) or ``env`` (the ideal step)"""
    nominal: bool = False
    """``real`` only: calm air and perfect sensing and link (the airframe's response stays)"""
    lead: float | None = None
    """seconds the observation is led over the sensor and link delays (``sim/obs_lead.py``);
    ``None`` (``--lead auto``): the mission's expected delays on the realistic vehicle"""
    speed: str = "air"
    """``real`` only: the action's speed is the airspeed sent (``air``, the world every
    shipped policy and sweep cell trained in) or over the ground through the wind triangle
    (``ground``, what ``eval`` and ``fly`` fly by default; ``sim/wind_triangle.py``)"""
    shield: bool = False
    """the safety shield (``sim/shield.py``) in the training envs; off: the shipped policies
    are trained without it and flown through it (``eval``, ``fly``)"""
    minutes: float | None = None
    """wall-clock budget (total over resumes); training stops at whichever budget ends first"""
    env_steps: int | None = None
    """env-step budget (total over resumes); one env-step = one env advanced one step"""
    device: str = "cpu"
    """torch device for the networks (cpu, cuda); the env stays on the CPU"""
    threads: int = 1
    """torch and numba CPU threads (1: more spin-wait on a shared 2-core machine)"""
    actor_hidden: list[int] = field(default_factory=lambda: [256, 256])
    """actor MLP hidden sizes (MCDDPG's)"""
    critic_hidden: list[int] = field(default_factory=lambda: [256, 256])
    """critic / value MLP hidden sizes (MCDDPG's Critic1's)"""
    lr_actor: float = 1e-3
    """actor Adam learning rate"""
    lr_critic: float = 1e-3
    """critic Adam learning rate"""
    gamma: float = 0.99
    """discount γ"""
    max_grad_norm: float = 10.0
    """gradient-norm clipping of every network's update"""
    fail_value: bool = False
    """value a failed episode's end (collision, out of bounds) as paying the step reward
    forever, r_step / (1 − γ), instead of 0, so crashing never beats flying on
    (docs/mcddpg.md, "fail_value"); only for a mission whose env does not price a failure
    itself (``rewards.failure_penalty``, docs/design.md "Failure semantics")"""
    eval_every_s: float = 60.0
    """seconds of training between deterministic evaluations"""
    eval_episodes: int = 200
    """episodes per evaluation (env seed 10_000 + seed: never used in training)"""
    checkpoint_every_s: float = 300.0
    """seconds between resume checkpoints (<run folder>/resume.pt); also written at the end"""
    log_every_s: float = 10.0
    """seconds between CSV rows"""
    out: str | None = None
    """where to write the policy checkpoint (the best evaluation's deterministic actor);
    default <run folder>/policy.pt"""
    run_dir: str | None = None
    """log/resume folder; default runs/<mission>-<algo>-s<seed>-<UTC time>"""
    resume: str | None = None
    """a run folder to continue from (its resume.pt): same args, exact continuation"""
    progress: bool = True
    """show a tqdm progress bar"""

    def check(self) -> None:
        """Refuse arguments no run can use (a learner adds its own checks)."""
        if self.minutes is None and self.env_steps is None:
            raise UserError("give a budget: --minutes or --env-steps")

    def prepare(self) -> tuple[torch.device, Mission, np.random.Generator]:
        """Check the arguments, set the threads and seed torch; → (device, mission, numpy
        RNG for exploration and replay sampling)."""
        self.check()
        set_threads(self.threads)
        dev = torch.device(self.device)
        if dev.type == "cuda" and not torch.cuda.is_available():
            raise UserError("--device cuda: no CUDA device available")
        mission = load_mission(self.mission)
        r = mission.rewards
        if self.fail_value and (r.on_failure == "continue" or r.failure_penalty != 0):
            why = ("no episode ends on a failure (rewards.on_failure: continue)"
                   if r.on_failure == "continue" else
                   f"its env already prices a failure (rewards.failure_penalty "
                   f"{r.failure_penalty:g})")
            raise UserError(f"--set fail_value=true: mission '{mission.name}': {why}; drop it")
        torch.manual_seed(self.seed)
        return dev, mission, np.random.default_rng(self.seed)

    def fail_bootstrap(self, mission: Mission) -> float | None:
        """What a failed episode's end bootstraps from: ``r_step / (1 − γ)`` with
        ``fail_value``, else None (0)."""
        return mission.rewards.step / (1.0 - self.gamma) if self.fail_value else None


@dataclass
class OffPolicyArgs(LearnerArgs):
    """The replay / TD-target settings of the off-policy learners (MCDDPG, MADDPG, MASAC,
    ISAC) on top of :class:`LearnerArgs`."""

    tau: float = 0.005
    """soft target update rate"""
    buffer_size: int = 300_000
    """replay capacity in UAV-transitions; env-transitions = this / N"""
    batch_size: int = 1024
    """UAV-samples per update: batch_size // N env-transitions of N UAVs each"""
    updates_per_step: float = 1.0
    """gradient updates per vectorized env step (of `envs` env-steps)"""
    learning_starts: int = 20_000
    """env-steps collected before the first update (at least n-step's horizon of every env)"""
    nstep: int = 1
    """n-step TD targets: up to n rewards of the same env summed before bootstrapping,
    stopping at an episode's end (docs/mcddpg.md, "nstep"); 1 = one-step"""

    def check(self) -> None:
        super().check()
        if self.nstep < 1:
            raise UserError(f"--set nstep={self.nstep}: must be ≥ 1")


# -- one step of an off-policy loop -----------------------------------------------------
def store_step(env, buf: ReplayBuffer, obs: np.ndarray, state: np.ndarray, act: np.ndarray,
               **extra: np.ndarray):
    """Step ``env`` with ``act`` and store the transitions in ``buf`` (with the ``extra``
    fields of the pre-step, e.g. MCDDPG's ``force``); → (next obs, next global state,
    reward, done, info), the arrays copied. A finished env's stored next obs is its final
    one (the env has already reset it); its next global state is the pre-step one, as the
    env exposes no final state (it only enters truncated transitions' targets: terminal
    ones do not bootstrap). ``term`` = done ∧ ¬truncated, ``fail`` = an end that is neither a
    timeout nor a success (a collision or out of bounds)."""
    nobs, rew, done, info = env.step(act)
    nstate = env.state()
    next_obs, next_state = nobs.copy(), nstate.copy()
    if done.any():
        next_obs[done] = info["final_obs"][done]
        next_state[done] = state[done]
    buf.add(obs=obs, state=state, act=act, rew=rew, next_obs=next_obs, next_state=next_state,
            term=(done & ~info["truncated"]).astype(np.float32),
            fail=(done & ~info["truncated"] & ~info["success"]).astype(np.float32),
            done=done.astype(np.float32), **extra)
    return nobs.copy(), nstate.copy(), rew, done, info


def learning_started(args: OffPolicyArgs, env_steps: int, num_envs: int) -> bool:
    """The learning gate: ``learning_starts`` env-steps stored, and at least ``nstep`` steps
    of every env (what an n-step sample needs)."""
    return env_steps >= max(args.learning_starts, args.nstep * num_envs)


def env_step_and_learn(run, args: OffPolicyArgs, env, buf: ReplayBuffer, obs: np.ndarray,
                       state: np.ndarray, act: np.ndarray, update: Callable[[], None],
                       before_updates: Callable[[], None] | None = None,
                       **extra: np.ndarray) -> tuple:
    """One step of an off-policy loop: step the env, store the transitions
    (:func:`store_step`), count the env-steps and episodes on ``run``, then — once
    :func:`learning_started` — call ``before_updates()`` (if given) and ``update()``
    ``args.updates_per_step`` times per vectorized step (a fractional rate carries over in
    ``run.counters["upd_acc"]``); → (next obs, next global state, info, learning)."""
    c = run.counters
    obs, state, rew, done, info = store_step(env, buf, obs, state, act, **extra)
    c["episodes"] += run.stats.record(rew, done, info)
    run.advance(env.num_envs)
    learning = learning_started(args, c["env_steps"], env.num_envs)
    if learning:
        if before_updates is not None:
            before_updates()
        c["upd_acc"] = c.get("upd_acc", 0.0) + args.updates_per_step
        while c["upd_acc"] >= 1.0:
            update()
            c["upd_acc"] -= 1.0
        run.advance(0)
    return obs, state, info, learning


# -- exact resume ---------------------------------------------------------------------------
RESUME_SAME = ("mission", "seed", "envs", "fidelity", "nominal", "lead", "speed", "actor_hidden",
               "critic_hidden", "buffer_size", "batch_size")
"""Arguments a resumed off-policy run must share with the run it continues."""
BEFORE_FIELD = {"fidelity": "env", "nominal": False, "shield": False, "lead": 0.0, "speed": "air"}
"""What a run recorded before it had these fields flew (the ideal env step)."""


def read_resume(args: Any, mission: Mission, same: tuple[str, ...] = RESUME_SAME) -> dict:
    """``<args.resume>/resume.pt`` (any learner's ``Args``), checked against the ``same``
    fields of ``args`` and against ``mission``."""
    path = Path(args.resume) / "resume.pt"
    if not path.is_file():
        raise CheckpointError(f"{path}: no resume checkpoint in that run folder")
    try:
        R = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        why = str(e).strip().splitlines()[0][:120] if str(e).strip() else type(e).__name__
        raise CheckpointError(f"{path}: not a readable resume checkpoint ({why})") from None
    for k in same:
        was = R["args"].get(k, BEFORE_FIELD.get(k))
        if was != getattr(args, k):
            raise CheckpointError(f"{path}: --{k.replace('_', '-')} {getattr(args, k)!r} "
                                  f"differs from the run's {was!r}")
    if R["mission_hash"] != mission.content_hash:
        raise CheckpointError(f"{path}: mission '{mission.name}' changed since the run began")
    return R


def training_state(args: LearnerArgs, mission: Mission, parts: dict, env, run,
                   buf: ReplayBuffer | None = None, rng: np.random.Generator | None = None,
                   **arrays: np.ndarray) -> dict:
    """Everything an exact resume needs: ``parts`` (networks, optimizers — anything with a
    ``state_dict`` —, plain tensors such as SAC's log α, and ``torch.Generator``s), the
    buffer and the numpy RNG (off-policy learners), the env, the global torch RNG, the
    run's counters and the loop's current ``arrays`` (obs, global state, …)."""
    def state(p):
        if isinstance(p, torch.Tensor):
            return p.detach().clone()
        return p.get_state() if isinstance(p, torch.Generator) else p.state_dict()
    R = {"args": asdict(args), "mission_hash": mission.content_hash,
         **{k: state(p) for k, p in parts.items()},
         "env": env_snapshot(env), "torch_rng": torch.get_rng_state(),
         **run.state_dict(), **{k: torch.from_numpy(v.copy()) for k, v in arrays.items()}}
    if buf is not None:
        R["buffer"] = buf.state_dict()
    if rng is not None:
        R["rng"] = json.dumps(rng.bit_generator.state)
    return R


def restore_training_state(R: dict, parts: dict, env, run, buf: ReplayBuffer | None = None,
                           rng: np.random.Generator | None = None,
                           arrays: tuple[str, ...] = ("obs", "state")) -> tuple:
    """The inverse of :func:`training_state`; → the loop's ``arrays``."""
    with torch.no_grad():
        for k, p in parts.items():
            if isinstance(p, torch.Tensor):
                p.copy_(R[k])
            elif isinstance(p, torch.Generator):
                p.set_state(R[k])
            else:
                p.load_state_dict(R[k])
    if buf is not None:
        buf.load_state_dict(R["buffer"])
    env_restore(env, R["env"])
    if rng is not None:
        if not isinstance(R.get("rng"), str):
            raise CheckpointError("resume.pt: its RNG state is in an older layout; this run "
                                  "cannot continue exactly (start a new one)")
        rng.bit_generator.state = json.loads(R["rng"])
    if "torch_rng" in R:  # on-policy runs saved before it was kept do not draw from it
        torch.set_rng_state(R["torch_rng"])
    run.load_state_dict(R)
    return tuple(R[k].numpy().copy() for k in arrays)


def start_or_resume(args: LearnerArgs, mission: Mission, parts: dict, env, run,
                    buf: ReplayBuffer | None = None, rng: np.random.Generator | None = None,
                    same: tuple[str, ...] = RESUME_SAME,
                    extra: dict[str, Callable[[], np.ndarray]] | None = None) -> tuple:
    """A fresh start (reset every env) or, with ``args.resume``, the saved run restored
    (:func:`read_resume` on the ``same`` fields, :func:`restore_training_state`); → the
    loop's (obs, global state, then the ``extra`` arrays: fresh values from their
    callables)."""
    extra = extra or {}
    if args.resume:
        return restore_training_state(read_resume(args, mission, same), parts, env, run,
                                      buf, rng, arrays=("obs", "state", *extra))
    obs = env.reset().copy()
    return (obs, env.state(), *(f() for f in extra.values()))
