"""Actor latency per decision tick, torch (.pt) against onnxruntime (.onnx), and the size of
a flight install with and without torch.

    .venv/bin/python bench/actor_latency.py --policy s4.pt --n 9,100
    .venv/bin/python bench/actor_latency.py --sizes .venv-fly .venv

One tick is the bridge's one batched call for the whole fleet: ``act(worldview)`` from
``uavbridge.bridge.policy.make_policy`` on an observation [N, OBS_DIM], exactly as ``fly``
calls it (torch on one thread, onnxruntime with one intra-op thread). The observations are
recorded from env rollouts of the policy itself. Each figure is the median and p99 over
``--ticks`` calls after a warm-up; the machine's load average is printed alongside (a
shared 2-core machine makes the tails pessimistic).

``--sizes A B``: the bytes under each venv's site-packages (A: the torch-free flight set,
tests/bridge/test_fly_torch_free.py builds it as ``.venv-fly``; B: a full install).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np


def recorded_obs(mission, act, rows: int) -> np.ndarray:
    from uavbridge.sim.env import UavEnv
    from uavbridge.sim.obs_spec import OBS_DIM
    env = UavEnv(mission, num_envs=max(1, -(-rows // (mission.uav.count * 20))), seed=7)
    obs, rec = env.obs, []
    while sum(len(r) for r in rec) < rows:
        rec.append(obs.reshape(-1, OBS_DIM).copy())
        a = act(SimpleNamespace(obs=obs.reshape(-1, OBS_DIM))).reshape(obs.shape[0], -1, 2)
        obs, *_ = env.step(a)
    return np.concatenate(rec)[:rows]


def time_ticks(act, obs: np.ndarray, n: int, ticks: int) -> tuple[float, float]:
    """(median, p99) µs of ``act`` on ``n`` vehicles, cycling through recorded rows."""
    views = [SimpleNamespace(obs=np.ascontiguousarray(obs[i:i + n]))
             for i in range(0, len(obs) - n + 1, max(1, n))] or [SimpleNamespace(obs=obs[:n])]
    for v in views[:50]:
        act(v)
    t = np.empty(ticks)
    for k in range(ticks):
        v = views[k % len(views)]
        t0 = time.perf_counter()
        act(v)
        t[k] = time.perf_counter() - t0
    return float(np.median(t) * 1e6), float(np.percentile(t, 99) * 1e6)


def latency(args) -> None:
    from uavbridge.bridge.policy import make_policy
    from uavbridge.mission import load_mission
    from uavbridge.policies.onnx_export import export_onnx
    mission = load_mission(args.mission)
    pt_act, _ = make_policy(args.policy, mission)
    with tempfile.TemporaryDirectory() as d:
        onnx_path = str(Path(d) / "actor.onnx")
        export_onnx(args.policy, onnx_path)
        onnx_act, _ = make_policy(onnx_path, mission)
        sizes = [int(s) for s in args.n.split(",")]
        obs = recorded_obs(mission, pt_act, max(sizes) * 40)
        print(f"{args.policy} on {mission.name} observations · {args.ticks} ticks · "
              f"load average {os.getloadavg()[0]:.1f} · {os.cpu_count()} CPUs")
        print(f"{'vehicles':>8}  {'torch p50 µs':>12}  {'torch p99':>9}  {'onnx p50 µs':>11}  "
              f"{'onnx p99':>8}  {'max |Δa|':>8}")
        for n in sizes:
            tp, tq = time_ticks(pt_act, obs, n, args.ticks)
            op, oq = time_ticks(onnx_act, obs, n, args.ticks)
            v = SimpleNamespace(obs=obs[:n])
            diff = float(np.abs(pt_act(v) - onnx_act(v)).max())
            print(f"{n:>8}  {tp:>12.1f}  {tq:>9.1f}  {op:>11.1f}  {oq:>8.1f}  {diff:>8.1e}")


def site_packages_bytes(venv: Path) -> int:
    py = venv / "bin" / "python"
    sp = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                        capture_output=True, text=True, check=True).stdout.strip()
    return sum(f.stat().st_size for f in Path(sp).rglob("*") if f.is_file() and not f.is_symlink())


def sizes(venvs: list[str]) -> None:
    for v in venvs:
        p = Path(v)
        has_torch = subprocess.run([str(p / "bin" / "python"), "-c", "import torch"],
                                   capture_output=True).returncode == 0
        print(f"{v}: {site_packages_bytes(p) / 2**20:,.0f} MiB in site-packages "
              f"({'with' if has_torch else 'without'} torch)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="s4.pt")
    ap.add_argument("--mission", default=None, help="default: the checkpoint's")
    ap.add_argument("--n", default="9,100", help="fleet sizes, comma-separated")
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--sizes", nargs="+", metavar="VENV", help="print site-packages sizes")
    a = ap.parse_args()
    if a.sizes:
        sizes(a.sizes)
        return
    if a.mission is None:
        from uavbridge.policies.registry import checkpoint_mission
        a.mission = checkpoint_mission(a.policy)
    latency(a)


if __name__ == "__main__":
    sys.exit(main())
