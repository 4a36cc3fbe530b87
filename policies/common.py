"""Pieces shared by the learning algorithms: MLPs, a replay buffer, env snapshots, the
checkpoint format and the evaluation glue.

Checkpoint format (a ``.pt`` written by :func:`save_checkpoint`, read back with
``torch.load(weights_only=True)`` only — no arbitrary unpickling)::

    {"format": "uavbridge-policy", "format_version": 1,
     "actor": {state_dict of the actor MLP},
     "meta": {"algo", "args", "mission", "mission_hash", "obs_spec", "action_spec",
              "actor_layers", "env_steps", "wall_time_s", "eval", "git_rev", "created"}}

:func:`load_policy` checks all of it against the mission it is asked to fly and raises
:class:`~uavbridge.errors.CheckpointError` with one line on any mismatch or damage.
"""

from __future__ import annotations

import datetime as _dt
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from uavbridge.errors import CheckpointError
from uavbridge.mission import Mission
from uavbridge.sim.obs_spec import OBS_DIM, spec_dict

FORMAT = "uavbridge-policy"
FORMAT_VERSION = 1
POLICIES_DIR = Path(__file__).resolve().parent
ACTION_SPEC = {
    "dim": 2,
    "low": -1.0,
    "high": 1.0,
    "meaning": "commanded velocity vector: direction = heading, |a| clipped to 1 maps to "
               "speed in [uav.min_speed, uav.max_speed]",
}
EVAL_SEED_OFFSET = 10_000
"""Evaluation during training uses env seed ``EVAL_SEED_OFFSET + train seed``: episodes
drawn from a seed no training env uses."""


# -- networks ----------------------------------------------------------------------------
def mlp(sizes: list[int], out_act: nn.Module | None = None) -> nn.Sequential:
    """Linear layers with ReLU between them; ``out_act`` after the last (if given)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


def actor_net(hidden: list[int]) -> nn.Sequential:
    """The shared per-UAV actor: local obs → tanh-bounded 2-D action."""
    return mlp([OBS_DIM, *hidden, 2], nn.Tanh())


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters()):
            t.lerp_(s, tau)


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
                    env_steps: int, wall_time_s: float, eval_figures: dict | None) -> dict:
    return {
        "algo": algo, "args": args, "mission": mission.name,
        "mission_hash": mission.content_hash, "num_uavs": mission.uav.count,
        "obs_spec": spec_dict(), "action_spec": dict(ACTION_SPEC),
        "actor_layers": list(actor_layers), "env_steps": int(env_steps),
        "wall_time_s": float(wall_time_s), "eval": eval_figures or {},
        "git_rev": git_revision(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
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


def check_compatible(path: str | Path, meta: dict, mission: Mission, strict_mission: bool
                     ) -> None:
    spec = spec_dict()
    got = meta["obs_spec"]
    if not isinstance(got, dict) or got.get("version") != spec["version"]:
        v = got.get("version") if isinstance(got, dict) else got
        raise CheckpointError(f"{path}: trained on observation spec v{v}, this uavbridge "
                              f"builds v{spec['version']}")
    if got.get("dim") != spec["dim"] or list(got.get("fields", [])) != spec["fields"]:
        raise CheckpointError(f"{path}: observation fields differ from this uavbridge's "
                              f"(dim {got.get('dim')} vs {spec['dim']})")
    a = meta["action_spec"]
    if not isinstance(a, dict) or (a.get("dim"), a.get("low"), a.get("high")) != (
            ACTION_SPEC["dim"], ACTION_SPEC["low"], ACTION_SPEC["high"]):
        raise CheckpointError(f"{path}: action spec {a} differs from this uavbridge's")
    if strict_mission:
        if meta["mission"] != mission.name:
            raise CheckpointError(f"{path}: trained for mission '{meta['mission']}', not "
                                  f"'{mission.name}' (pass --mission {meta['mission']})")
        if meta["mission_hash"] != mission.content_hash:
            raise CheckpointError(f"{path}: mission '{mission.name}' changed since training "
                                  f"(content hash {str(meta['mission_hash'])[:12]} vs "
                                  f"{mission.content_hash[:12]})")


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
    actor = mlp(layers, nn.Tanh())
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
