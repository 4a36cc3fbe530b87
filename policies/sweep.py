"""``uavbridge compare``'s engine: the cells of a sweep, training and evaluating one cell, and
the two backends that run them — Ray (one task per cell) or local processes.

A **cell** is one (mission, algo, seed[, β variant]) run. Its ``spec`` (a JSON dict, what a
worker receives) holds the learner's full ``Args`` (``env_steps`` = the sweep's budget,
``progress=False``, its own ``run_dir`` and checkpoint path) and the held-out evaluation
(episodes, env seed: the same for every cell). A worker trains with the learner's
``train``, loads the shipped checkpoint exactly as ``uavbridge eval`` does and evaluates
it; the result is a JSON dict (``status`` ``ok`` or ``error``). Files of a sweep folder::

    cells/<cell>.pt      the cell's policy checkpoint (the learner's model selection)
    cells/<cell>.json    its result, written atomically once it is done: a re-run skips it
    runs/<cell>/         the learner's run folder (args.json, progress.csv, eval.csv, …)
                         plus cell.log (the local backend's worker output)

A cell killed half-way continues from its run folder's ``resume.pt`` (written every
``checkpoint_every_s`` and at the end) when the sweep is started again with the same
arguments.
"""

from __future__ import annotations

import json
import os
import secrets
import socket
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

from uavbridge.errors import UserError
from uavbridge.policies.sweep_store import NOT_CONFIG, Result, Spec, write_json

SWEEP_FIELDS = ("mission", "seed", "env_steps", "minutes", "out", "run_dir", "resume",
                "progress", "threads", "device")
"""Args fields ``compare`` sets itself (``--set`` may not)."""


def thread_env(threads: int) -> dict[str, str]:
    """A cell's native thread pools sized to its CPU share (no oversubscription)."""
    n = str(max(1, threads))
    return {"OMP_NUM_THREADS": n, "MKL_NUM_THREADS": n, "OPENBLAS_NUM_THREADS": n,
            "NUMBA_NUM_THREADS": n}


TOKEN_FILE = ".sweep-token"


def cell_name(mission: str, algo: str, seed: int, beta: str | None = None,
              critic2: str | None = None) -> str:
    return "-".join([mission, algo] + ([f"beta{beta}"] if beta is not None else [])
                    + ([f"c2{critic2}"] if critic2 is not None else [])
                    + [f"s{seed}"])


def make_spec(out: Path, mission: str, mission_hash: str, algo: str, seed: int, args: Any,
              eval_episodes: int, eval_seed: int, beta: str | None = None,
              critic2: str | None = None) -> Spec:
    """The spec of one cell; ``args`` is the learner's ``Args`` (its paths are set here)."""
    from uavbridge.policies.learner import env_world  # torch: not at the driver's import
    name = cell_name(mission, algo, seed, beta, critic2)
    out = out.resolve()
    args.run_dir = str(out / "runs" / name)
    args.out = str(out / "cells" / f"{name}.pt")
    args.resume, args.progress = None, False
    return {"cell": name, "mission": mission, "mission_hash": mission_hash, "algo": algo,
            "seed": seed, "beta": beta,
            "args": asdict(args),
            # held out in the world it trained in (vehicle, weather, shield, lead): the MDP
            # it learned; `uavbridge eval` with the same flags gives the same figures
            "eval": {"episodes": eval_episodes, "seed": eval_seed, "world": env_world(args)},
            "out_dir": str(out)}


def _one_line(e: BaseException) -> str:
    msg = str(e).strip().splitlines()
    return f"{type(e).__name__}: {msg[0][:300]}" if msg else type(e).__name__


def _can_resume(run_dir: Path, args: dict, algo: str) -> bool:
    """The run folder holds a resume.pt of exactly this configuration."""
    try:
        saved = json.loads((run_dir / "args.json").read_text())
    except (OSError, ValueError):
        return False
    if not (run_dir / "resume.pt").is_file() or saved.get("algo") != algo:
        return False
    keep = [k for k in args if k not in NOT_CONFIG]
    return all(saved.get(k) == args[k] for k in keep)


def evaluate_cell(spec: Spec, checkpoint: str) -> dict:
    """The held-out figures of a cell's checkpoint (``spec["eval"]``)."""
    from uavbridge.mission import load_mission
    from uavbridge.policies.checkpoint import load_policy
    from uavbridge.policies.evaluation import eval_figures, torch_policy
    from uavbridge.sim.rollout import evaluate

    ev, dev = spec["eval"], spec["args"]["device"]
    mission = load_mission(spec["args"]["mission"])
    actor, _ = load_policy(checkpoint, mission, device=dev)
    return eval_figures(evaluate(mission, torch_policy(actor, dev), ev["episodes"],
                                 ev["seed"], **ev.get("world", {})))


def reevaluate(spec: Spec, res: Result) -> Result:
    """A finished cell evaluated again under ``spec["eval"]`` (its training stands)."""
    t0 = time.perf_counter()
    try:
        heldout = evaluate_cell(spec, spec["args"]["out"])
    except Exception as e:  # noqa: BLE001 — one cell's failure must not end the sweep
        return {**res, "status": "error", "error": f"evaluation: {_one_line(e)}",
                "traceback": traceback.format_exc()}
    out = {k: v for k, v in res.items() if k != "stale_eval"}
    return {**out, "eval": spec["eval"], "heldout": heldout,
            "eval_wall_s": time.perf_counter() - t0,
            "reevaluated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def run_cell(spec: Spec, log: Callable[..., Any] = print) -> Result:
    """Train and evaluate one cell; never raises (a failure is a ``status: error`` result)."""
    t0 = time.perf_counter()
    base = {k: spec[k] for k in ("cell", "mission", "mission_hash", "algo", "seed", "beta",
                                 "args", "eval")}
    base["host"] = socket.gethostname()
    phase = "setup"
    try:
        from uavbridge.policies.algos import algo_module

        mod = algo_module(spec["algo"])
        a = mod.Args(**spec["args"])
        run_dir = Path(a.run_dir)
        resumed = _can_resume(run_dir, spec["args"], spec["algo"])
        if resumed:
            a.resume = str(run_dir)
            log(f"{spec['cell']}: continuing from {run_dir / 'resume.pt'}")
        phase = "training"
        summary = mod.train(a, log=log)
        t1 = time.perf_counter()
        phase = "evaluation"
        heldout = evaluate_cell(spec, summary["out"])
        t2 = time.perf_counter()
        return {**base, "status": "ok", "resumed": resumed, "train": summary,
                "heldout": heldout, "train_wall_s": t1 - t0, "eval_wall_s": t2 - t1,
                "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    except BaseException as e:  # noqa: BLE001 — a cell's failure must not end the sweep
        if isinstance(e, KeyboardInterrupt):
            raise
        return {**base, "status": "error", "error": f"{phase}: {_one_line(e)}",
                "traceback": traceback.format_exc(), "wall_s": time.perf_counter() - t0}


def _die_with_parent() -> None:
    """A local worker ends when its driver does, even one killed with SIGKILL: no orphan
    goes on writing into a run folder that the next sweep trains again."""
    parent = int(os.environ.get("UAVBRIDGE_SWEEP_PARENT", "0"))
    if sys.platform.startswith("linux"):
        import ctypes
        import signal
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if parent and os.getppid() != parent:
        sys.exit(1)


def _cell_main(spec_path: str) -> int:
    """``python -m uavbridge.policies.sweep SPEC.json``: the local backend's worker."""
    _die_with_parent()
    spec = json.loads(Path(spec_path).read_text())
    res = run_cell(spec)
    if res["status"] == "error":
        print(res["traceback"], file=sys.stderr)
    write_json(Path(spec_path).with_suffix(".out.json"), res)
    return 0


# -- backends ----------------------------------------------------------------------------
OnDone = Callable[[Spec, Result], None]


def run_local(specs: list[Spec], workers: int, on_done: OnDone) -> None:
    """Each cell in its own ``python`` process, ``workers`` at a time. A crashed process
    (segfault, out of memory) is that cell's error, not the sweep's."""
    pending, running = list(specs), {}
    env = {**os.environ, **thread_env(specs[0]["args"]["threads"] if specs else 1),
           "UAVBRIDGE_SWEEP_PARENT": str(os.getpid())}
    try:
        while pending or running:
            while pending and len(running) < workers:
                spec = pending.pop(0)
                run_dir = Path(spec["args"]["run_dir"])
                run_dir.mkdir(parents=True, exist_ok=True)
                sp = Path(spec["out_dir"]) / "cells" / f".{spec['cell']}.spec.json"
                write_json(sp, spec)
                sp.with_suffix(".out.json").unlink(missing_ok=True)
                logf = (run_dir / "cell.log").open("a")  # every attempt's output
                p = subprocess.Popen([sys.executable, "-m", "uavbridge.policies.sweep", str(sp)],
                                     stdout=logf, stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True)
                running[p] = (spec, sp, logf)
            time.sleep(0.25)
            for p in [p for p in running if p.poll() is not None]:
                spec, sp, logf = running.pop(p)
                logf.close()
                outp = sp.with_suffix(".out.json")
                try:
                    res = json.loads(outp.read_text())
                except (OSError, ValueError):
                    res = {"cell": spec["cell"], "status": "error",
                           "error": f"worker process exited with code {p.returncode} "
                                    f"(log: {Path(spec['args']['run_dir']) / 'cell.log'})"}
                outp.unlink(missing_ok=True)
                sp.unlink(missing_ok=True)
                on_done(spec, res)
    finally:
        for p, (_, _, logf) in running.items():  # interrupted: stop the cells still running
            try:
                os.killpg(p.pid, 15)
                p.wait(timeout=10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                p.kill()
            logf.close()


def _ray_cell(spec: Spec) -> Result:
    """A Ray task. On a node that does not see the sweep folder (a cluster without shared
    storage) the cell runs in a temp folder and sends back its small files."""
    out = Path(spec["out_dir"])
    try:
        shared = (out / TOKEN_FILE).read_text() == spec["token"]
    except OSError:
        shared = False
    if shared:  # the cell's output in its run folder, as with the local backend
        import contextlib
        run_dir = Path(spec["args"]["run_dir"])
        run_dir.mkdir(parents=True, exist_ok=True)
        with (run_dir / "cell.log").open("a") as fh, contextlib.redirect_stdout(fh), \
                contextlib.redirect_stderr(fh):
            res = run_cell(spec)
            if res["status"] == "error":
                print(res["traceback"], file=fh)
        return res
    with tempfile.TemporaryDirectory(prefix="uavbridge-cell-") as tmp:
        local = json.loads(json.dumps(spec))
        local["out_dir"] = tmp
        for k in ("run_dir", "out"):
            local["args"][k] = spec["args"][k].replace(str(out), tmp, 1)
        res = run_cell(local)
        res["args"] = spec["args"]
        if "train" in res:  # where the files will be once the driver has written them
            res["train"].update(run_dir=spec["args"]["run_dir"], out=spec["args"]["out"])
        files = {}
        for p in Path(tmp).rglob("*"):
            if p.is_file() and p.name != "resume.pt" and p.stat().st_size < 64 << 20:
                files[str(p.relative_to(tmp))] = p.read_bytes()
        res["_files"] = files
        return res


def ray_available() -> bool:
    """Installed (found without importing it: the local backend never pays its import)."""
    import importlib.util
    return importlib.util.find_spec("ray") is not None


LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


def _loopback_only(on: bool) -> Callable[[], None]:
    """Ray's single-machine mode (its default on macOS and Windows) for the local instance:
    the node IP is 127.0.0.1, so GCS, raylet, workers and agents all listen on the loopback
    only (``_node_ip_address="127.0.0.1"`` alone is turned back into the host's address).
    Ray reads the switch at import; the processes it starts read the variable. Returns the
    undo."""
    from ray._private import ray_constants
    old_env, old_const = os.environ.get(LOOPBACK_ENV), ray_constants.ENABLE_RAY_CLUSTER
    if on:
        os.environ[LOOPBACK_ENV] = "0"
        ray_constants.ENABLE_RAY_CLUSTER = False

    def undo() -> None:
        ray_constants.ENABLE_RAY_CLUSTER = old_const
        if old_env is None:
            os.environ.pop(LOOPBACK_ENV, None)
        else:
            os.environ[LOOPBACK_ENV] = old_env
    return undo


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """Fail in seconds on a cluster address nothing answers at (ray.init retries for
    minutes). ``auto`` and addresses without a port are left to Ray."""
    hostport = address.split("://", 1)[-1]
    host, colon, port = hostport.rpartition(":")
    if not colon or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as e:
        raise UserError(f"--ray-address {address}: nothing answers there ({e.strerror or e})"
                        ) from None


def run_ray(specs: list[Spec], workers: int, on_done: OnDone, address: str | None = None,
            threads: int = 1, gpus_per_cell: float = 0.0) -> None:
    """One Ray task per cell (``num_cpus=threads``, ``num_gpus=gpus_per_cell``). Without
    ``address``: a new in-process local Ray instance of ``workers × threads`` CPUs
    (``workers`` cells at a time) on the loopback only, no dashboard; it is shut down at
    the end, whatever happens."""
    import logging

    import ray

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    kw: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False,
                              logging_level=logging.WARNING,
                              runtime_env={"env_vars": thread_env(threads)})
    undo = _loopback_only(not address)
    try:
        if address:
            ray.init(address=address, **kw)
        else:
            # address="local": a new instance, never a cluster that RAY_ADDRESS or the last
            # `ray start` (/tmp/ray/ray_current_cluster) points to. Token authentication
            # is Ray's default for it: its warning saying so is not for our users.
            logging.getLogger("ray._private.authentication.authentication_token_setup"
                              ).setLevel(logging.ERROR)
            ray.init(address="local", num_cpus=workers * threads,
                     _node_ip_address="127.0.0.1", **kw)
    except Exception as e:  # ConnectionError, a version mismatch, no free ports…
        ray.shutdown()
        undo()
        hint = ("; a cluster with token authentication (Ray's default) also needs "
                "RAY_AUTH_MODE=token and its token" if address and
                not os.environ.get("RAY_AUTH_MODE") else "")
        raise UserError(f"ray.init: {_one_line(e)}{hint}") from None
    try:
        have = ray.cluster_resources()
        if have.get("CPU", 0) < threads or have.get("GPU", 0) < gpus_per_cell:
            raise UserError(f"the Ray cluster has {have.get('CPU', 0):g} CPUs and "
                            f"{have.get('GPU', 0):g} GPUs; a cell asks for {threads} CPU(s) "
                            f"and {gpus_per_cell:g} GPU(s)")
        token = secrets.token_hex(8)
        for d in {s["out_dir"] for s in specs}:
            (Path(d) / TOKEN_FILE).write_text(token)
        # max_calls=1: a fresh worker process per cell (memory, GPU and threads of one cell
        # never carry into the next); max_retries=0: a crashed cell is reported, not rerun
        task = ray.remote(num_cpus=threads, num_gpus=gpus_per_cell, max_retries=0,
                          max_calls=1)(_ray_cell)
        refs = {task.remote({**s, "token": token}): s for s in specs}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for r in done:
                spec = refs.pop(r)
                try:
                    res = ray.get(r)
                except Exception as e:  # the worker died (RayTaskError, WorkerCrashedError…)
                    res = {"cell": spec["cell"], "status": "error",
                           "error": f"ray task: {_one_line(e)}"}
                for rel, data in (res.pop("_files", None) or {}).items():
                    dst = Path(spec["out_dir"]) / rel
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    tmp = dst.with_name(f".{dst.name}.tmp")
                    tmp.write_bytes(data)
                    tmp.replace(dst)
                on_done(spec, res)
    finally:
        ray.shutdown()
        undo()
        for d in {s["out_dir"] for s in specs}:
            (Path(d) / TOKEN_FILE).unlink(missing_ok=True)


if __name__ == "__main__":
    sys.exit(_cell_main(sys.argv[1]))
