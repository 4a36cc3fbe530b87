"""Pieces shared by the learning algorithms (their networks: ``policies/nets.py``): the
centralized critics' input, a replay buffer, env snapshots, the checkpoint format, the
evaluation glue, and the plumbing the off-policy baselines (MADDPG, MASAC, ISAC) share:
their common arguments, storing a step, n-step TD targets and exact resume.

Checkpoint format (a ``.pt`` written by :func:`save_checkpoint`, read back with
``torch.load(weights_only=True)`` only — no arbitrary unpickling)::

    {"format": "uavbridge-policy", "format_version": 1,
     "actor": {state_dict of the actor MLP},
     "meta": {"algo", "args", "mission", "mission_hash", "flight_hash", "obs_spec",
              "action_spec", "actor_layers", "env_steps", "wall_time_s", "eval", "git_rev",
              "created", and "actor_frame" when it is not "world"}}

``mission_hash`` covers the whole mission; ``flight_hash`` all of it but the training-only
``apf:`` field, and is what :func:`load_policy` checks (older checkpoints without it are
held to ``mission_hash``).

:func:`load_policy` checks all of it against the mission it is asked to fly and raises
:class:`~uavbridge.errors.CheckpointError` with one line on any mismatch or damage.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import subprocess
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from uavbridge.errors import CheckpointError, UserError
from uavbridge.mission import Mission, load_mission
# torch-free, so the .onnx loader (uavbridge/bridge/onnx_policy.py) checks the same things
from uavbridge.policies.compat import ACTION_SPEC, check_compatible
from uavbridge.policies.nets import ACTOR_FRAMES, actor_net
from uavbridge.sim.obs_spec import OBS_DIM, spec_dict

FORMAT = "uavbridge-policy"
FORMAT_VERSION = 1
POLICIES_DIR = Path(__file__).resolve().parent
EVAL_SEED_OFFSET = 10_000
"""Evaluation during training uses env seed ``EVAL_SEED_OFFSET + train seed``: episodes
drawn from a seed no training env uses."""


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters()):
            t.lerp_(s, tau)


# -- centralized critics (MCDDPG's Critic1, MADDPG, MASAC) ---------------------------------
def cyclic_perm(n: int) -> torch.Tensor:
    """``perm[i] = [i, i+1, …, i−1] mod n``: agent i's own action first."""
    return (torch.arange(n)[:, None] + torch.arange(n)[None, :]) % n


def critic_input(obs: torch.Tensor, state: torch.Tensor, act: torch.Tensor,
                 perm: torch.Tensor, own_act: torch.Tensor | None = None) -> torch.Tensor:
    """[B, N, O + S + 2N]: per agent own obs, global state, own action, others' actions.
    ``own_act`` (if given) replaces the own-action slot, so gradients flow only there."""
    B, N, _ = obs.shape
    rolled = act[:, perm]                       # [B, N, N, 2], own first
    if own_act is not None:
        rolled = torch.cat([own_act[:, :, None], rolled[:, :, 1:]], dim=2)
    return torch.cat([obs, state[:, None].expand(B, N, state.shape[-1]),
                      rolled.reshape(B, N, 2 * N)], dim=-1)


# -- replay buffer ------------------------------------------------------------------------
class ReplayBuffer:
    """Ring buffer of env-level transitions (all UAVs of one env step together, so a
    centralized critic sees everyone's obs and actions). numpy storage, float32.

    Fields (each first dim = capacity): ``obs`` [N,O], ``state`` [S], ``act`` [N,2],
    ``rew`` [N], ``next_obs`` [N,O], ``next_state`` [S], ``force`` [N,2], ``term`` () (episode
    ended, no bootstrap), ``fail`` () (ended by a collision or leaving the bounds), ``done``
    () (ended for any reason, truncation included: where an n-step return stops).

    ``block`` is the number of envs each :meth:`add` writes (the vectorized env's batch):
    the capacity is a multiple of it, so env ``e``'s next transition sits ``block`` slots
    after this one — which is what :meth:`sample_nstep` walks along.
    """

    def __init__(self, capacity: int, n_uavs: int, obs_dim: int, state_dim: int,
                 act_dim: int = 2, block: int = 1):
        self.block = max(1, int(block))
        self.capacity = max(self.block, int(capacity) // self.block * self.block)
        self.pos, self.size = 0, 0
        C, N = self.capacity, n_uavs
        f = np.float32
        self.data = {
            "obs": np.zeros((C, N, obs_dim), f), "state": np.zeros((C, state_dim), f),
            "act": np.zeros((C, N, act_dim), f), "rew": np.zeros((C, N), f),
            "next_obs": np.zeros((C, N, obs_dim), f), "next_state": np.zeros((C, state_dim), f),
            "force": np.zeros((C, N, 2), f), "term": np.zeros((C,), f),
            "fail": np.zeros((C,), f), "done": np.zeros((C,), f),
        }

    def add(self, **batch: np.ndarray) -> None:
        """Add ``B`` transitions (every field with leading dim ``B``); copies."""
        B = len(batch["obs"])
        idx = (self.pos + np.arange(B)) % self.capacity
        for k, v in self.data.items():
            v[idx] = batch[k] if k in batch else 0
        self.pos = (self.pos + B) % self.capacity
        self.size = min(self.size + B, self.capacity)

    def sample(self, n: int, rng: np.random.Generator, device: torch.device
               ) -> dict[str, torch.Tensor]:
        idx = rng.integers(0, self.size, n)
        return {k: torch.from_numpy(v[idx]).to(device) for k, v in self.data.items()}

    def sample_nstep(self, n: int, nstep: int, gamma: float, rng: np.random.Generator,
                     device: torch.device) -> dict[str, torch.Tensor]:
        """``n`` n-step transitions: ``rew`` = Σ_k γ^k r_k over up to ``nstep`` steps of the
        same env, stopping after the first ``done``; ``next_obs``/``next_state``/``term``/
        ``fail`` of the last step included; ``disc`` = γ^m for the m steps summed.
        Starts are drawn among transitions whose ``nstep − 1`` successors are written."""
        B, C = self.block, self.capacity
        span = (nstep - 1) * B
        valid = self.size - span
        if valid <= 0:
            raise ValueError("replay buffer holds fewer steps than the n-step horizon")
        start = (self.pos - self.size + rng.integers(0, valid, n)) % C
        steps = (start[:, None] + B * np.arange(nstep)[None, :]) % C          # [n, nstep]
        d = self.data
        done = d["done"][steps]                                              # [n, nstep]
        alive = np.cumprod(np.concatenate([np.ones((n, 1), np.float32), 1.0 - done[:, :-1]],
                                          axis=1), axis=1)                   # step k counted
        disc = (gamma ** np.arange(nstep, dtype=np.float64)).astype(np.float32)
        rew = (d["rew"][steps] * (alive * disc)[:, :, None]).sum(axis=1)      # [n, N]
        m = alive.sum(axis=1).astype(np.int64)                                # 1 … nstep
        last = (start + B * (m - 1)) % C
        out = {k: d[k][start] for k in ("obs", "state", "act", "force")}
        out.update({k: d[k][last] for k in ("next_obs", "next_state", "term", "fail")})
        out["rew"] = rew.astype(np.float32)
        out["disc"] = (gamma ** m.astype(np.float64)).astype(np.float32)
        return {k: torch.from_numpy(np.ascontiguousarray(v)).to(device) for k, v in out.items()}

    def state_dict(self) -> dict:
        n = self.size
        return {"pos": self.pos, "size": n, "capacity": self.capacity,
                **{k: torch.from_numpy(v[:n].copy()) for k, v in self.data.items()}}

    def load_state_dict(self, d: dict) -> None:
        if d["capacity"] != self.capacity:
            raise CheckpointError(f"replay buffer capacity {d['capacity']} ≠ {self.capacity}")
        self.pos, self.size = int(d["pos"]), int(d["size"])
        for k, v in self.data.items():
            if k in d:  # a field added later stays 0 for an older buffer
                v[:self.size] = d[k].numpy()


# -- env snapshots (exact resume) -------------------------------------------------------
def env_snapshot(env) -> dict:
    """Everything the env carries between steps, as tensors. The env has no public
    snapshot API; this copies its state, scratch and output buffers (numpy arrays)."""
    snap: dict[str, Any] = {"cur": env._cur}
    for name, tup in (("st", env._st), ("sc", env._sc), ("b0", env._bufs[0]),
                      ("b1", env._bufs[1])):
        for f in tup._fields:
            snap[f"{name}.{f}"] = torch.from_numpy(np.array(getattr(tup, f), copy=True))
    return snap


def env_restore(env, snap: dict) -> None:
    for name, tup in (("st", env._st), ("sc", env._sc), ("b0", env._bufs[0]),
                      ("b1", env._bufs[1])):
        for f in tup._fields:
            dst = getattr(tup, f)
            src = snap[f"{name}.{f}"].numpy()
            if src.shape != dst.shape:
                raise CheckpointError(f"env snapshot field {name}.{f} has shape {src.shape}, "
                                      f"the env {dst.shape} (different --envs or mission?)")
            np.copyto(dst, src)
    env._cur = int(snap["cur"])


# -- checkpoints --------------------------------------------------------------------------
def git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=POLICIES_DIR,
                             capture_output=True, text=True, timeout=5)
        rev = out.stdout.strip()
        if out.returncode != 0 or not rev:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=POLICIES_DIR, capture_output=True, text=True, timeout=5)
        return rev + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def checkpoint_meta(mission: Mission, algo: str, args: dict, actor_layers: list[int],
                    env_steps: int, wall_time_s: float, eval_figures: dict | None,
                    git_rev: str | None = None, actor_frame: str = "world") -> dict:
    """``git_rev``: the code the run started on (default: HEAD now). ``actor_frame`` is
    recorded only when it is not ``world``, so older checkpoints read as they always did."""
    return {
        "algo": algo, "args": args, "mission": mission.name,
        "mission_hash": mission.content_hash, "flight_hash": mission.flight_hash,
        "num_uavs": mission.uav.count,
        "obs_spec": spec_dict(), "action_spec": dict(ACTION_SPEC),
        "actor_layers": list(actor_layers), "env_steps": int(env_steps),
        "wall_time_s": float(wall_time_s), "eval": eval_figures or {},
        "git_rev": git_rev or git_revision(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        **({} if actor_frame == "world" else {"actor_frame": actor_frame}),
    }


def save_checkpoint(path: str | Path, actor: nn.Module, meta: dict) -> None:
    """Write atomically (temp file + rename), weights on the CPU."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {"format": FORMAT, "format_version": FORMAT_VERSION,
            "actor": {k: v.detach().cpu().clone() for k, v in actor.state_dict().items()},
            "meta": meta}
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)


def resolve_policy_path(name: str | Path) -> Path:
    """``s4.pt`` (no directory part) that does not exist here → the packaged ``policies/``."""
    p = Path(name)
    if p.exists() or len(p.parts) > 1:
        return p
    packaged = POLICIES_DIR / p.name
    return packaged if packaged.exists() else p


def read_checkpoint(path: str | Path) -> dict:
    """Load and validate the structure; any damage → :class:`CheckpointError`."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such policy file")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, not a torch file, unsafe pickle, ...
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise CheckpointError(f"{path}: not a readable policy checkpoint ({msg[:160]})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a uavbridge policy checkpoint")
    if blob.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format version {blob.get('format_version')}"
                              f", this uavbridge reads {FORMAT_VERSION}")
    meta, weights = blob.get("meta"), blob.get("actor")
    if not isinstance(meta, dict) or not isinstance(weights, dict):
        raise CheckpointError(f"{path}: checkpoint lacks its metadata or actor weights")
    for key in ("algo", "mission", "mission_hash", "obs_spec", "action_spec", "actor_layers"):
        if key not in meta:
            raise CheckpointError(f"{path}: checkpoint metadata lacks '{key}'")
    return blob


def load_policy(path: str | Path, mission: Mission, strict_mission: bool = True,
                device: str | torch.device = "cpu") -> tuple[nn.Module, dict]:
    """The actor of a checkpoint, checked against ``mission``; → (actor in eval mode, meta)."""
    path = resolve_policy_path(path)
    blob = read_checkpoint(path)
    meta = blob["meta"]
    check_compatible(path, meta, mission, strict_mission)
    layers = meta["actor_layers"]
    if (not isinstance(layers, list) or len(layers) < 2 or layers[0] != OBS_DIM
            or layers[-1] != 2 or not all(isinstance(x, int) and x > 0 for x in layers)):
        raise CheckpointError(f"{path}: bad actor layer sizes {layers}")
    frame = meta.get("actor_frame", "world")
    if frame not in ACTOR_FRAMES:
        raise CheckpointError(f"{path}: unknown actor frame {frame!r} "
                              f"(this version knows {', '.join(ACTOR_FRAMES)})")
    actor = actor_net(layers[1:-1], frame)
    try:
        actor.load_state_dict(blob["actor"])
    except (RuntimeError, KeyError, TypeError) as e:
        raise CheckpointError(f"{path}: actor weights do not fit its layer sizes "
                              f"({str(e).splitlines()[0][:120]})") from None
    if not all(torch.isfinite(p).all() for p in actor.parameters()):
        raise CheckpointError(f"{path}: actor weights contain NaN or infinity")
    return actor.to(device).eval(), meta


# -- evaluation glue ------------------------------------------------------------------------
def torch_policy(actor: nn.Module, device: str | torch.device = "cpu"):
    """A :data:`uavbridge.sim.rollout.Policy` flying ``actor`` deterministically."""
    dev = torch.device(device)

    @torch.no_grad()
    def act(obs: np.ndarray, env) -> np.ndarray:
        a = actor(torch.from_numpy(np.ascontiguousarray(obs)).to(dev))
        return a.cpu().numpy().astype(np.float32)
    return act


def eval_figures(res) -> dict:
    """The few numbers a checkpoint and the CSV log keep from an EvalResult."""
    d = res.summary()
    d["success_ci95"] = list(d["success_ci95"])
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


# -- off-policy plumbing (MADDPG, MASAC, ISAC) ----------------------------------------------
@dataclass
class OffPolicyArgs:
    """The arguments MADDPG, MASAC and ISAC share: those every learner has
    (``policies/algos.py``) and the replay / TD-target settings, with MCDDPG's defaults
    (``policies/mcddpg.py`` documents where they come from). Each learner's ``Args``
    extends it."""

    mission: str = "s3"
    """packaged mission name (s1…s5) or a YAML path"""
    seed: int = 0
    """training seed: torch init, exploration, replay sampling and the training envs' seed"""
    envs: int = 256
    """parallel training envs"""
    minutes: float | None = None
    """wall-clock budget (total over resumes); training stops at whichever budget ends first"""
    env_steps: int | None = None
    """env-step budget (total over resumes); one env-step = one env advanced one step"""
    device: str = "cpu"
    """torch device for the networks (cpu, cuda); the env and the replay buffer stay on the CPU"""
    threads: int = 1
    """torch and numba CPU threads (1: more spin-wait on a shared 2-core machine)"""
    actor_hidden: list[int] = field(default_factory=lambda: [256, 256])
    """actor MLP hidden sizes (MCDDPG's)"""
    critic_hidden: list[int] = field(default_factory=lambda: [256, 256])
    """critic MLP hidden sizes (MCDDPG's Critic1's)"""
    lr_actor: float = 1e-3
    """actor Adam learning rate"""
    lr_critic: float = 1e-3
    """critic Adam learning rate"""
    gamma: float = 0.99
    """discount γ"""
    tau: float = 0.005
    """soft target update rate"""
    buffer_size: int = 300_000
    """replay capacity in UAV-transitions; env-transitions = this / N"""
    batch_size: int = 1024
    """UAV-samples per update: batch_size // N env-transitions of N UAVs each"""
    updates_per_step: float = 1.0
    """gradient updates per vectorized env step (of `envs` env-steps)"""
    learning_starts: int = 20_000
    """env-steps collected before the first update"""
    nstep: int = 1
    """n-step TD targets: up to n rewards of the same env summed before bootstrapping,
    stopping at an episode's end (docs/mcddpg.md, "nstep"); 1 = one-step"""
    fail_value: bool = False
    """value a failed episode's end (collision, out of bounds) as paying the step reward
    forever, r_step / (1 − γ), instead of 0, so crashing never beats flying on
    (docs/mcddpg.md, "fail_value")"""
    max_grad_norm: float = 10.0
    """gradient-norm clipping of every network's update"""
    eval_every_s: float = 60.0
    """seconds of training between deterministic evaluations"""
    eval_episodes: int = 200
    """episodes per evaluation (env seed 10_000 + seed: never used in training)"""
    checkpoint_every_s: float = 300.0
    """seconds between resume checkpoints (runs/<name>/resume.pt); also written at the end"""
    log_every_s: float = 10.0
    """seconds between CSV rows"""
    out: str = "runs/policy.pt"
    """where to write the policy checkpoint (the best evaluation's deterministic actor)"""
    run_dir: str | None = None
    """log/resume folder; default runs/<mission>-<algo>-s<seed>-<UTC time>"""
    resume: str | None = None
    """a run folder to continue from (its resume.pt): same args, exact continuation"""
    progress: bool = True
    """show a tqdm progress bar"""

    def prepare(self) -> tuple[torch.device, Mission, np.random.Generator]:
        """Check the arguments, set the threads and seed torch; → (device, mission, numpy
        RNG for exploration and replay sampling)."""
        from uavbridge.policies.runlog import set_threads  # runlog imports this module
        if self.minutes is None and self.env_steps is None:
            raise UserError("give a budget: --minutes or --env-steps")
        if self.nstep < 1:
            raise UserError(f"--set nstep={self.nstep}: must be ≥ 1")
        set_threads(self.threads)
        dev = torch.device(self.device)
        if dev.type == "cuda" and not torch.cuda.is_available():
            raise UserError("--device cuda: no CUDA device available")
        mission = load_mission(self.mission)
        torch.manual_seed(self.seed)
        return dev, mission, np.random.default_rng(self.seed)


def store_step(env, buf: ReplayBuffer, obs: np.ndarray, state: np.ndarray, act: np.ndarray):
    """Step ``env`` with ``act`` and store the transitions in ``buf``; → (next obs, next
    global state, reward, done, info), the arrays copied. A finished env's stored next obs
    is its final one (the env has already reset it); its next global state is the pre-step
    one, as the env exposes no final state (it only enters truncated transitions' targets:
    terminal ones do not bootstrap). ``term`` = done ∧ ¬truncated, ``fail`` = collision or
    out of bounds."""
    nobs, rew, done, info = env.step(act)
    nstate = env.state()
    next_obs, next_state = nobs.copy(), nstate.copy()
    if done.any():
        next_obs[done] = info["final_obs"][done]
        next_state[done] = state[done]
    buf.add(obs=obs, state=state, act=act, rew=rew, next_obs=next_obs, next_state=next_state,
            term=(done & ~info["truncated"]).astype(np.float32),
            fail=(done & (info["collision"] | info["out_of_bounds"])).astype(np.float32),
            done=done.astype(np.float32))
    return nobs.copy(), nstate.copy(), rew, done, info


def env_step_and_learn(run, args: OffPolicyArgs, env, buf: ReplayBuffer, obs: np.ndarray,
                       state: np.ndarray, act: np.ndarray, update) -> tuple:
    """One step of an off-policy loop: step the env, store the transitions
    (:func:`store_step`), count the env-steps and episodes on ``run``, then — once
    ``args.learning_starts`` env-steps (and enough for an n-step return) are stored — call
    ``update()`` ``args.updates_per_step`` times per vectorized step (a fractional rate
    carries over in ``run.counters["upd_acc"]``); → (next obs, next global state, learning)."""
    c = run.counters
    obs, state, rew, done, info = store_step(env, buf, obs, state, act)
    c["episodes"] += run.stats.record(rew, done, info)
    run.advance(env.num_envs)
    learning = c["env_steps"] >= max(args.learning_starts, args.nstep * env.num_envs)
    if learning:
        c["upd_acc"] = c.get("upd_acc", 0.0) + args.updates_per_step
        while c["upd_acc"] >= 1.0:
            update()
            c["upd_acc"] -= 1.0
        run.advance(0)
    return obs, state, learning


def sample_batch(buf: ReplayBuffer, n: int, nstep: int, gamma: float,
                 rng: np.random.Generator, device: torch.device) -> dict[str, torch.Tensor]:
    """``n`` env-transitions, n-step if ``nstep > 1``; ``disc`` [n] is the bootstrap
    discount γ^m either way."""
    if nstep > 1:
        return buf.sample_nstep(n, nstep, gamma, rng, device)
    b = buf.sample(n, rng, device)
    b["disc"] = torch.full((n,), gamma, device=device)
    return b


def td_target(b: dict[str, torch.Tensor], q_next: torch.Tensor,
              fail_value: float | None) -> torch.Tensor:
    """``y = r + γ^m (1 − term) q_next`` per UAV ([B, N]); with ``fail_value`` (the value
    of paying the step reward forever) a failed episode's end bootstraps from it instead
    of 0."""
    boot = (b["disc"] * (1.0 - b["term"]))[:, None] * q_next
    y = b["rew"] + boot
    if fail_value is not None:
        y = y + (b["disc"] * fail_value * b["fail"])[:, None]
    return y


RESUME_SAME = ("mission", "seed", "envs", "actor_hidden", "critic_hidden", "buffer_size",
               "batch_size")
"""Arguments a resumed off-policy run must share with the run it continues."""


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
        if R["args"][k] != getattr(args, k):
            raise CheckpointError(f"{path}: --{k.replace('_', '-')} {getattr(args, k)!r} "
                                  f"differs from the run's {R['args'][k]!r}")
    if R["mission_hash"] != mission.content_hash:
        raise CheckpointError(f"{path}: mission '{mission.name}' changed since the run began")
    return R


def training_state(args: OffPolicyArgs, mission: Mission, parts: dict, buf: ReplayBuffer,
                   env, rng: np.random.Generator, run, **arrays: np.ndarray) -> dict:
    """Everything an exact resume needs: ``parts`` (networks, optimizers — anything with a
    ``state_dict`` —, plain tensors such as SAC's log α, and ``torch.Generator``s), the
    buffer, the env, the numpy and the global torch RNG, the run's counters and the loop's
    current ``arrays`` (obs, global state)."""
    def state(p):
        if isinstance(p, torch.Tensor):
            return p.detach().clone()
        return p.get_state() if isinstance(p, torch.Generator) else p.state_dict()
    return {"args": asdict(args), "mission_hash": mission.content_hash,
            **{k: state(p) for k, p in parts.items()},
            "buffer": buf.state_dict(), "env": env_snapshot(env),
            "rng": json.dumps(rng.bit_generator.state), "torch_rng": torch.get_rng_state(),
            **run.state_dict(), **{k: torch.from_numpy(v.copy()) for k, v in arrays.items()}}


def restore_training_state(R: dict, parts: dict, buf: ReplayBuffer, env,
                           rng: np.random.Generator, run) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of :func:`training_state`; → the loop's (obs, global state)."""
    with torch.no_grad():
        for k, p in parts.items():
            if isinstance(p, torch.Tensor):
                p.copy_(R[k])
            elif isinstance(p, torch.Generator):
                p.set_state(R[k])
            else:
                p.load_state_dict(R[k])
    buf.load_state_dict(R["buffer"])
    env_restore(env, R["env"])
    rng.bit_generator.state = json.loads(R["rng"])
    torch.set_rng_state(R["torch_rng"])
    run.load_state_dict(R)
    return R["obs"].numpy().copy(), R["state"].numpy().copy()


def start_or_resume(args: OffPolicyArgs, mission: Mission, parts: dict, buf: ReplayBuffer,
                    env, rng: np.random.Generator, run) -> tuple[np.ndarray, np.ndarray]:
    """A fresh start (reset every env) or, with ``args.resume``, the saved run restored
    (:func:`read_resume`, :func:`restore_training_state`); → the loop's (obs, global state)."""
    if args.resume:
        return restore_training_state(read_resume(args, mission), parts, buf, env, rng, run)
    return env.reset().copy(), env.state()
