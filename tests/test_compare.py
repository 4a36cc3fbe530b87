"""``uavbridge compare``: tiny sweeps (a few hundred env-steps, 32-unit networks) through the
Ray backend on a local Ray instance and through local processes; resume; bad input."""

import json
import os
import re

import numpy as np
import pytest

from uavbridge.cli import main
from uavbridge.seeds import HELD_OUT_SEED

TINY = ["--env-steps", "384", "--eval-episodes", "8", "--eval-every", "1",
        "--set", "envs=8", "--set", "mcddpg.actor_hidden=32,32",
        "--set", "mcddpg.critic_hidden=32,32", "--set", "mcddpg.buffer_size=3000",
        "--set", "mcddpg.batch_size=48", "--set", "mcddpg.learning_starts=64",
        "--set", "eval_episodes=8", "--set", "log_every_s=0"]


def compare_here(capsys, *args):
    """The driver in this process (the local backend's cells still run in their own)."""
    rc = main(["compare", *args, *TINY])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def cell_lines(stdout):
    """The lines of trained cells ("[ 1/2] s3-mcddpg-s0  success …")."""
    return [ln for ln in stdout.splitlines() if re.match(r"\[\s*\d+/\d+\]", ln)]


def test_ray_backend_tiny_sweep(tmp_path, capsys, monkeypatch):
    """Two cells (MCDDPG β = DDP and β = 0.5 on s3) as two Ray tasks on a local instance."""
    pytest.importorskip("ray")
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")  # a new local instance, never joined
    from uavbridge.mission import load_mission
    from uavbridge.policies.checkpoint import load_policy
    from uavbridge.policies.evaluation import torch_policy
    from uavbridge.sim.rollout import evaluate

    import ray
    seen = {}
    real_init = ray.init

    def init(*a, **kw):  # what the local instance listens on, through Ray's public API
        ctx = real_init(*a, **kw)
        seen["ip"] = {n["NodeManagerAddress"] for n in ray.nodes()}
        seen["gcs"] = ray.get_runtime_context().gcs_address
        return ctx
    monkeypatch.setattr(ray, "init", init)
    out = tmp_path / "sweep"
    rc, stdout, err = compare_here(capsys, "--missions", "s3", "--algos", "mcddpg", "--seeds",
                                   "1", "--betas", "ddp,0.5", "--ablation-missions", "s3",
                                   "--backend", "ray", "--workers", "2", "--out", str(out))
    assert rc == 0, stdout + err
    assert "2 to run on ray" in stdout and len(cell_lines(stdout)) == 2
    assert seen["ip"] == {"127.0.0.1"} and seen["gcs"].startswith("127.0.0.1:"), seen
    assert "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER" not in os.environ  # restored
    res = json.loads((out / "results.json").read_text())
    cells = {c["cell"]: c for c in res["cells"]}
    assert set(cells) == {"s3-mcddpg-s0", "s3-mcddpg-beta0.5-s0"}
    assert all(c["status"] == "ok" and c["train"]["env_steps"] >= 384 for c in cells.values())
    assert res["plan"]["ablation"]["s3"] == {"ddp": ["s3-mcddpg-s0"],
                                             "0.5": ["s3-mcddpg-beta0.5-s0"]}
    table = (out / "table.md").read_text()
    assert "| mcddpg |" in table and "MCDDPG (paper, Table V) | 0.97 | 56.3" in table
    assert "384 env-steps" in table and "not reached" in table
    abl = (out / "ablation.md").read_text()
    assert "| DDP (Eq. 32) |" in abl and "| fixed 0.5 |" in abl
    for png in ("curves_s3.png", "ablation_s3.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the held-out figures are what `uavbridge eval --shield off` measures on the cell's
    # checkpoint: the world it trained in
    m = load_mission("s3")
    actor, _ = load_policy(out / "cells" / "s3-mcddpg-beta0.5-s0.pt", m)
    world = cells["s3-mcddpg-beta0.5-s0"]["eval"]["world"]
    assert world == {"fidelity": "real", "nominal": False, "shield": False, "lead": None,
                     "speed": "air"}
    again = evaluate(m, torch_policy(actor), 8, HELD_OUT_SEED, shield=False, speed="air").summary()
    assert again["success_rate"] == cells["s3-mcddpg-beta0.5-s0"]["heldout"]["success_rate"]
    assert again["mean_steps"] == cells["s3-mcddpg-beta0.5-s0"]["heldout"]["mean_steps"]
    assert not list(out.rglob("resume.pt")) and not (out / ".sweep-token").exists()
    assert (out / "runs" / "s3-mcddpg-s0" / "cell.log").is_file()
    assert not (out / ".lock").exists()


def test_local_backend_resume_and_changed_config(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = ["--missions", "s3", "--algos", "mcddpg", "--seeds", "2", "--backend", "local",
            "--workers", "2", "--out", str(out)]
    rc, stdout, err = compare_here(capsys, *args)
    assert rc == 0, stdout + err
    assert len(cell_lines(stdout)) == 2 and "2/2 cells ok" in stdout
    first = json.loads((out / "results.json").read_text())
    assert [c["seed"] for c in first["cells"]] == [0, 1]
    assert "| mcddpg | " in (out / "table.md").read_text()
    assert (out / "runs" / "s3-mcddpg-s1" / "eval.csv").is_file()

    # a killed sweep: one cell done, one not → --report-only trains nothing and reports
    # the one, a re-run trains only the other
    (out / "cells" / "s3-mcddpg-s1.json").unlink()
    rc, stdout, err = compare_here(capsys, *args, "--report-only")
    assert rc == 0 and "report of 1/2 cells" in stdout and not cell_lines(stdout), stdout + err
    assert "(1 not run yet)" in (out / "table.md").read_text()
    assert not (out / "cells" / "s3-mcddpg-s1.json").exists()
    rc, stdout, err = compare_here(capsys, *args)
    assert rc == 0, stdout + err
    assert "1 done before, 1 to run" in stdout
    assert [ln.split()[1] for ln in cell_lines(stdout)] == ["s3-mcddpg-s1"]
    again = json.loads((out / "results.json").read_text())
    assert again["cells"][0] == first["cells"][0]

    # a cell evaluated in another world than its spec's (the evaluation changed, not the
    # training): evaluated again from its checkpoint, not trained again
    cj = out / "cells" / "s3-mcddpg-s0.json"
    stored = json.loads(cj.read_text())
    assert stored["eval"]["world"] == {"fidelity": "real", "nominal": False, "shield": False,
                                       "lead": None, "speed": "air"}
    stored["eval"]["world"]["shield"] = True
    cj.write_text(json.dumps(stored))
    rc, stdout, err = compare_here(capsys, *args)
    assert rc == 0 and "(1 to evaluate again: their evaluation changed), 0 to run" in stdout, \
        stdout + err
    assert "[evaluated again] s3-mcddpg-s0" in stdout and not cell_lines(stdout)
    again = json.loads(cj.read_text())
    assert again["eval"]["world"]["shield"] is False and "reevaluated" in again
    assert again["train"] == stored["train"]
    assert ("in the world each cell trained in (the realistic vehicle, randomized, lead auto, "
            "shield off)") in (out / "table.md").read_text()

    # the same folder with another budget is refused, not mixed
    rc = main(["compare", *args, *TINY[:1], "400", *TINY[2:]])
    err = capsys.readouterr().err
    assert rc == 2 and "env_steps=384 (now 400)" in err, err


def test_failed_cell_is_a_line_not_a_lost_sweep(tmp_path, capsys):
    out = tmp_path / "sweep"
    rc, stdout, err = compare_here(capsys, "--missions", "s3", "--algos", "mcddpg", "--seeds",
                                   "1", "--backend", "local", "--out", str(out),
                                   "--set", "mcddpg.critic2=bogus")
    assert rc == 1, stdout + err
    (line,) = cell_lines(stdout)
    assert "s3-mcddpg-s0" in line and "FAILED: training: UserError" in line
    res = json.loads((out / "results.json").read_text())
    assert res["cells"][0]["status"] == "error"
    assert not (out / "cells" / "s3-mcddpg-s0.json").exists()  # a re-run tries it again
    assert "failed (1)" in (out / "table.md").read_text()


@pytest.mark.parametrize("extra, msg", [
    (["--algos", "mcddpg,nope"], "--algos: unknown nope"),
    (["--missions", "s3,nowhere"], "no such mission"),
    (["--seeds", "0"], "--seeds 0"),
    (["--seeds", "0,7"], "--eval-seed 7"),
    (["--seeds", "1", "--eval-seed", "10000"], "periodic evaluation of seed 0"),
    (["--betas", "ddp,1.5"], "outside [0, 1]"),
    (["--set", "mission=s4"], "compare sets mission"),
    (["--set", "mcddpg.no_such=1"], "unknown field"),
    (["--set", "mappo.lr=1"], "not an algo of this sweep"),
    (["--ray-address", "127.0.0.1:1", "--backend", "local"], "--ray-address"),
    (["--report-only"], "no finished cell of this plan"),
    (["--report-only", "--rerun"], "not with --rerun"),
])
def test_bad_input_exits_2_with_one_line(extra, msg, capsys, tmp_path):
    rc = main(["compare", "--algos", "mcddpg", "--env-steps", "100", "--out",
               str(tmp_path), *extra])
    err = capsys.readouterr().err
    assert rc == 2 and msg in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "plan.json").exists()


def test_unreachable_ray_cluster_fails_fast(capsys, tmp_path):
    pytest.importorskip("ray")
    import socket
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc = main(["compare", "--algos", "mcddpg", "--env-steps", "100", "--out", str(tmp_path),
               "--ray-address", f"127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert rc == 2 and "nothing answers there" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "plan.json").exists()


def test_ray_requested_but_not_installed(monkeypatch, capsys, tmp_path):
    import uavbridge.policies.sweep as sweep
    monkeypatch.setattr(sweep, "ray_available", lambda: False)
    rc = main(["compare", "--backend", "ray", "--env-steps", "100", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "ray is not installed" in err and len(err.strip().splitlines()) == 1


def test_dry_run_lists_cells_and_dedups_the_ddp_variant(capsys, tmp_path):
    rc = main(["compare", "--missions", "s3", "--algos", "mcddpg", "--seeds", "2",
               "--ablations", "--env-steps", "100", "--out", str(tmp_path), "--dry-run"])
    out = capsys.readouterr().out
    cells = [ln.split()[0] for ln in out.splitlines()[1:]]
    assert rc == 0 and len(cells) == 2 + 2 * (5 + 6) and "s3-mcddpg-s0" in cells
    assert "s3-mcddpg-betaddp-s0" not in cells and "s4-mcddpg-beta0-s1" in cells
    assert not (tmp_path / "plan.json").exists()


def test_ray_task_without_shared_storage_sends_its_files_back(tmp_path):
    """On a cluster node that does not see --out, the cell runs in a temp folder and returns
    its checkpoint and logs for the driver to write."""
    from uavbridge.cli import build_parser
    from uavbridge.commands.compare import build_plan
    from uavbridge.policies.sweep import _ray_cell

    out = tmp_path / "sweep"
    args = build_parser().parse_args(["compare", "--missions", "s3", "--algos", "mcddpg",
                                      "--seeds", "1", "--out", str(out), *TINY])
    _, (spec,) = build_plan(args)
    res = _ray_cell({**spec, "token": "not-this-node"})
    assert res["status"] == "ok", res.get("traceback")
    files = res.pop("_files")
    assert {"cells/s3-mcddpg-s0.pt", "runs/s3-mcddpg-s0/eval.csv",
            "runs/s3-mcddpg-s0/args.json"} <= set(files)
    assert res["train"]["run_dir"] == spec["args"]["run_dir"] == res["args"]["run_dir"]
    assert not out.exists()


def test_sets_per_algo_and_per_mission(tmp_path):
    from uavbridge.cli import build_parser
    from uavbridge.commands.compare import build_plan

    args = build_parser().parse_args([
        "compare", "--missions", "s3,s4", "--algos", "mcddpg", "--seeds", "1", "--env-steps",
        "100", "--out", str(tmp_path), "--set", "mcddpg.nstep=5", "--set", "envs=64",
        "--set", "s4:mcddpg.critic2=eq15"])
    plan, specs = build_plan(args)
    a = {s["mission"]: s["args"] for s in specs}
    assert a["s3"]["nstep"] == a["s4"]["nstep"] == 5 and a["s3"]["envs"] == 64
    assert (a["s3"]["critic2"], a["s4"]["critic2"]) == ("velocity", "eq15")
    assert a["s3"]["env_steps"] == 100 and a["s3"]["threads"] == 1 and not a["s3"]["progress"]
    assert "s4:mcddpg.critic2=eq15" in plan["settings"]


def _fake_cell(out, cell, mission, algo, seed, success, cost, evals, beta=None):
    """A finished cell's result and its run folder's eval.csv (env_steps, wall_s, success)."""
    run_dir = out / "runs" / cell
    run_dir.mkdir(parents=True)
    rows = ["env_steps,wall_s,episodes,success_rate"] + [f"{e},{w},200,{s}" for e, w, s in evals]
    (run_dir / "eval.csv").write_text("\n".join(rows) + "\n")
    return {"cell": cell, "mission": mission, "algo": algo, "seed": seed, "beta": beta,
            "status": "ok", "args": {"run_dir": str(run_dir)}, "train_wall_s": 60.0,
            "eval_wall_s": 1.0, "heldout": {"episodes": 500, "success_rate": success,
                                             "avg_step_cost": cost,
                                             "collision_rate": 1 - success,
                                             "out_of_bounds_rate": 0.0, "timeout_rate": 0.0}}


def test_report_figures_and_time_to_target(tmp_path):
    from uavbridge.policies.curves import read_eval_csv
    from uavbridge.policies.sweep_report import write_report

    out = tmp_path
    res = {
        "s3-mcddpg-s0": _fake_cell(out, "s3-mcddpg-s0", "s3", "mcddpg", 0, 1.0, 50.0,
                                   [(1e6, 60, 0.5), (2e6, 120, 0.98), (3e6, 180, 0.99)]),
        "s3-mcddpg-s1": _fake_cell(out, "s3-mcddpg-s1", "s3", "mcddpg", 1, 0.9, 60.0,
                                   [(1e6, 60, 0.97), (2e6, 120, 0.9), (3e6, 180, 0.9)]),
        "s3-base-s0": _fake_cell(out, "s3-base-s0", "s3", "base", 0, 0.5, None,
                                 [(1e6, 60, 0.2), (2e6, 120, 0.5)]),
        "s3-base-s1": {"cell": "s3-base-s1", "status": "error", "error": "boom"},
    }  # s3-base-s2: not run yet (an interrupted sweep's report)
    plan = {"missions": ["s3"], "algos": ["mcddpg", "base"], "seeds": [0, 1],
            "env_steps": 3_000_000, "eval_episodes": 500, "eval_seed": 7, "settings": [],
            "cells": list(res), "main": {"s3": {"mcddpg": ["s3-mcddpg-s0", "s3-mcddpg-s1"],
                                                 "base": ["s3-base-s0", "s3-base-s1",
                                                          "s3-base-s2"]}},
            "ablation": {}, "ablation_missions": [], "betas": []}
    write_report(out, plan, res)
    t = (out / "table.md").read_text()
    assert "| mcddpg | 0.950 ± 0.071 | 55.0 ± 7.1 |" in t
    assert "| base | 0.500 (1 seed) (1 failed) (1 not run yet) | n/a |" in t
    assert "| s3 | 0.950 ± 0.071 | 0.97 | -0.020 | 55.0 ± 7.1 | 56.3 | -1.3 |" in t
    # seed 0 reaches 0.97 at 2 M / 2 min, seed 1 at 1 M / 1 min
    assert "| s3 | 0.97 | mcddpg | 2/2 | 1.50 M ± 0.71 M | 1.5 ± 0.7 |" in t
    assert "| s3 | 0.97 | base | 0/1 | not reached | not reached |" in t
    assert "best baseline base: not reached" in t
    # pooled over seeds: 950 of 1000 episodes, the step cost weighted by successes
    from uavbridge.sim.rollout import wilson
    lo, hi = wilson(950, 1000)
    assert f"| s3 | mcddpg | 1000 | 0.950 ({lo:.3f}–{hi:.3f}) | 0.050 | 0.000 | 0.000 | 54.7 |" in t
    assert "| s3 | base | 500 | 0.500 (" in t and "| 0.000 | n/a |" in t
    summary = json.loads((out / "results.json").read_text(), parse_constant=pytest.fail)["summary"]
    assert summary["base"]["s3"]["success"] == {"mean": 0.5, "std": None}
    assert summary["mcddpg"]["s3"]["success"] == {"mean": 0.95, "std": pytest.approx(0.0707, 1e-3)}
    assert (out / "curves_s3.png").read_bytes()[:4] == b"\x89PNG"

    # a continued run redid its last evaluations: the later lineage wins
    d = out / "rewound"
    d.mkdir()
    (d / "eval.csv").write_text("env_steps,wall_s,success_rate\n1,1,0.1\n2,2,0.2\n3,3,0.3\n"
                                "2,2,0.25\n4,4,0.4\n")
    c = read_eval_csv(d)
    assert c["env_steps"].tolist() == [1, 2, 4] and c["success_rate"].tolist() == [0.1, 0.25, 0.4]


def test_one_sweep_per_folder(tmp_path, capsys):
    from uavbridge.commands.compare import _lock
    held = _lock(tmp_path)
    rc = main(["compare", "--algos", "mcddpg", "--env-steps", "100", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "another compare is running" in err, err
    held.close()


def test_minutes_budget_and_the_papers_point_mass_rows(tmp_path, capsys):
    """--minutes: every cell trains the same wall-clock (env_steps unbounded); the report
    says so, and p3 reads the paper's scenario 3 for MCDDPG and MAPPO."""
    from uavbridge.cli import build_parser
    from uavbridge.commands.compare import build_plan
    from uavbridge.policies.sweep_report import write_report

    args = build_parser().parse_args([
        "compare", "--missions", "p3", "--algos", "mappo,mcddpg", "--seeds", "2",
        "--minutes", "15", "--out", str(tmp_path)])
    plan, specs = build_plan(args)
    assert {(s["args"]["minutes"], s["args"]["env_steps"]) for s in specs} == {(15.0, None)}
    assert plan["minutes"] == 15.0 and plan["env_steps"] is None
    res = {"p3-mappo-s0": _fake_cell(tmp_path, "p3-mappo-s0", "p3", "mappo", 0, 0.8, 70.0,
                                     [(1e6, 300, 0.5), (2e6, 900, 0.8)])}
    write_report(tmp_path, plan, res)
    t = (tmp_path / "table.md").read_text()
    assert "Budget: 15 min of wall-clock per cell" in t
    assert "| MAPPO (paper, Table V) | 0.90 | 70.4 |" in t
    res["p3-mappo-s0"].update(args={**res["p3-mappo-s0"]["args"], "mission": "p3"},
                              eval={"world": {"fidelity": "real", "nominal": False,
                                              "shield": False, "lead": None}})
    write_report(tmp_path, plan, res)
    assert "in the world each cell trained in (the point mass, shield off)" in \
        (tmp_path / "table.md").read_text()
    assert "| MCDDPG (paper, Table V) | 0.97 | 56.3 |" in t
    assert "| p3 | 0.97 | mappo | 0/1 | not reached | not reached |" in t
    assert "| p3 | 0.97 | mcddpg | — | not run yet | — |" in t  # no cell finished yet
    rc = main(["compare", "--algos", "mcddpg", "--out", str(tmp_path / "x"), "--minutes", "0"])
    err = capsys.readouterr().err
    assert rc == 2 and "--minutes must be > 0" in err and "Traceback" not in err, err


def test_critic2_ablation_cells_and_table(tmp_path, capsys):
    """--critic2 arima,lstm: MCDDPG cells with those Critic2 forms beside the main
    (velocity) cell on the ablation missions; critic2.md tabulates them."""
    from uavbridge.cli import build_parser
    from uavbridge.commands.compare import build_plan
    from uavbridge.policies.sweep_report import write_report

    args = build_parser().parse_args([
        "compare", "--missions", "p3", "--algos", "mcddpg", "--seeds", "1", "--minutes", "15",
        "--critic2", "arima,lstm", "--ablation-missions", "p3", "--out", str(tmp_path)])
    plan, specs = build_plan(args)
    assert plan["critic2_ablation"] == {"p3": {"velocity": ["p3-mcddpg-s0"],
                                               "arima": ["p3-mcddpg-c2arima-s0"],
                                               "lstm": ["p3-mcddpg-c2lstm-s0"]}}
    assert {s["cell"]: s["args"]["critic2"] for s in specs} == {
        "p3-mcddpg-s0": "velocity", "p3-mcddpg-c2arima-s0": "arima",
        "p3-mcddpg-c2lstm-s0": "lstm"}
    res = {c: _fake_cell(tmp_path, c, "p3", "mcddpg", 0, sr, 60.0, [(1e5, 60, sr)])
           for c, sr in (("p3-mcddpg-s0", 0.5), ("p3-mcddpg-c2arima-s0", 0.25))}
    # Fig. 12's panels come from progress.csv; an older run's file has no c2_loss column
    runs = tmp_path / "runs"
    (runs / "p3-mcddpg-s0" / "progress.csv").write_text(
        "env_steps,return,critic_loss,q_mean\n1000,-30,2.0,-3\n2000,-20,1.0,-2\n")
    (runs / "p3-mcddpg-c2arima-s0" / "progress.csv").write_text(
        "env_steps,return,critic_loss,q_mean,c2_loss\n1000,-35,3.0,-4,nan\n2000,-25,1.5,-3,\n")
    write_report(tmp_path, plan, res)
    t = (tmp_path / "critic2.md").read_text()
    assert "| velocity | 0.500 (1 seed) | 60.0 (1 seed) |" in t and "| arima | 0.250 (1 seed) |" in t
    assert "| lstm | not run yet | — |" in t
    assert (tmp_path / "critic2_train_p3.png").read_bytes()[:4] == b"\x89PNG"
    from uavbridge.policies.curves import read_run_csv
    from uavbridge.policies.sweep_plots import mean_curve
    cols = ("return", "critic_loss", "c2_loss")
    old_run = read_run_csv(runs / "p3-mcddpg-s0", "progress.csv", cols, strict=False)
    arima = read_run_csv(runs / "p3-mcddpg-c2arima-s0", "progress.csv", cols, strict=False)
    assert old_run["critic_loss"].tolist() == [2.0, 1.0] and np.isnan(old_run["c2_loss"]).all()
    assert mean_curve([old_run, arima], "env_steps", "c2_loss") is None  # neither logs it
    xs, mean, lo, hi = mean_curve([old_run, arima], "env_steps", "return")
    assert xs.tolist() == [1000, 2000] and mean.tolist() == [-32.5, -22.5] and lo[0] == -35
    assert read_run_csv(runs / "p3-mcddpg-s0", "progress.csv", cols)["env_steps"].size == 0
    rc = main(["compare", "--algos", "mcddpg", "--minutes", "1", "--critic2", "gru",
               "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "--critic2: unknown gru" in err, err


def test_a_moved_sweep_folder_reports_the_same(tmp_path):
    """A record keeps its files' paths relative to the sweep folder and the report finds each
    run under the folder it reads, so a sweep folder moved or cloned elsewhere still reports."""
    from uavbridge.policies.sweep_store import record
    from uavbridge.policies.sweep_report import write_report

    out, cell = tmp_path / "here", "s3-mcddpg-s0"
    res = _fake_cell(out, cell, "s3", "mcddpg", 0, 1.0, 50.0, [(1e6, 60, 0.5), (2e6, 120, 0.98)])
    res["train"] = {"run_dir": res["args"]["run_dir"], "out": str(out / "cells" / f"{cell}.pt")}
    record({"cell": cell, "out_dir": str(out), "args": res["args"]}, res)
    stored = json.loads((out / "cells" / f"{cell}.json").read_text())
    assert stored["args"]["run_dir"] == stored["train"]["run_dir"] == f"runs/{cell}"
    assert stored["train"]["out"] == f"cells/{cell}.pt"

    moved = tmp_path / "elsewhere"
    out.rename(moved)
    plan = {"missions": ["s3"], "algos": ["mcddpg"], "seeds": [0], "env_steps": 2_000_000,
            "eval_episodes": 500, "eval_seed": 7, "settings": [], "cells": [cell],
            "main": {"s3": {"mcddpg": [cell]}}, "ablation": {}, "ablation_missions": [],
            "betas": []}
    write_report(moved, plan, {cell: stored})
    assert "| s3 | 0.97 | mcddpg | 1/1 |" in (moved / "table.md").read_text()
    cells = json.loads((moved / "results.json").read_text())["cells"]
    assert cells[0]["args"]["run_dir"] == f"runs/{cell}"


def test_a_record_from_before_a_field_stands_for_the_value_it_ran_with():
    """Records written before ``speed`` existed flew the airspeed as sent: they stand for a
    spec with ``speed=air`` and not for one with ``ground``."""
    from uavbridge.policies.sweep_store import config_of
    old = {"algo": "mcddpg", "mission_hash": "h", "args": {"mission": "s3", "seed": 0},
           "eval": {"episodes": 5, "seed": 9, "world": {"fidelity": "real", "lead": None}}}
    now = {**old, "args": {**old["args"], "speed": "air"},
           "eval": {**old["eval"], "world": {**old["eval"]["world"], "speed": "air"}}}
    assert config_of(old) == config_of(now)
    other = {**now, "args": {**now["args"], "speed": "ground"}}
    assert config_of(old) != config_of(other)
