import json
import math
import subprocess
import sys
from dataclasses import asdict

import pytest
import yaml

from uavbridge.mission import load_mission
from uavbridge.policies.algos import ALGOS, algo_module
from uavbridge.policies.recipes import RECIPES_FILE

MISSIONS = sorted(yaml.safe_load(RECIPES_FILE.read_text()))  # those with a shipped recipe


def run(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "uavbridge.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_sim_reports_and_draws(tmp_path):
    png = tmp_path / "s3.png"
    r = run("sim", "--mission", "s3", "--episodes", "8", "--png", str(png))
    assert r.returncode == 0, r.stderr
    assert "success rate" in r.stdout and "avg step cost" in r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sim_json_is_one_object():
    r = run("sim", "--mission", "s4", "--policy", "random", "--episodes", "5", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["episodes"] == 5 and d["success_rate"] == 0.0 and d["collision_rate"] >= 0


def test_sim_json_deterministic(capsys):
    from uavbridge.cli import main
    # two processes: this one and a fresh one
    a = run("sim", "--mission", "s3", "--episodes", "6", "--seed", "4", "--json").stdout
    assert main(["sim", "--mission", "s3", "--episodes", "6", "--seed", "4", "--json"]) == 0
    assert capsys.readouterr().out == a


def test_user_errors_exit_2_without_traceback(tmp_path, capsys):
    from uavbridge.cli import main
    # the message and exit code in this process; one real process for what reaches stderr
    for args in (["sim", "--mission", "nope"], ["sim", "--episodes", "0"]):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, (args, err)
    r = run("sim", "--mission", "s3", "--episodes", "1", "--png",
            str(tmp_path / "no" / "dir" / "x.png"))
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_closed_output_pipe_is_quiet():
    """`uavbridge sim … | head -0`: the reader is gone before the report is written."""
    p = subprocess.Popen([sys.executable, "-m", "uavbridge.cli", "sim", "--mission", "s3",
                          "--policy", "random", "--episodes", "4"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    rc = p.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert rc == 141


def _train_args(*argv):
    from uavbridge.cli import build_parser
    from uavbridge.commands.train import build_args
    return build_args(build_parser().parse_args(["train", *argv]))[1]


@pytest.mark.parametrize("name", MISSIONS)
def test_train_defaults_are_the_shipped_recipe(name, tmp_path):
    """`train --mission sN --out X`, no --set: the shipped sN.pt's training arguments (s1-s3
    were trained on the first potential field, where Critic2's eq15 form still taught;
    every mission now needs the velocity form: policies/README.md)."""
    import torch

    from uavbridge.policies.checkpoint import POLICIES_DIR
    a = asdict(_train_args("--mission", name, "--out", str(tmp_path / "p.pt")))
    shipped = torch.load(POLICIES_DIR / f"{name}.pt", weights_only=True)["meta"]["args"]
    ignore = {"out", "run_dir", "progress", "resume", "fail_value"} | (
        {"critic2"} if shipped.get("critic2") == "eq15" else set())
    assert {k: v for k, v in shipped.items() if k not in ignore} == \
        {k: a[k] for k in shipped if k not in ignore}
    assert a["critic2"] == "velocity" and a["out"] == str(tmp_path / "p.pt")
    # the shipped runs' fail_value target is now the mission's own failure price
    r = load_mission(name).rewards
    assert shipped["fail_value"] and not a["fail_value"]
    assert math.isclose(r.failure_penalty, a["gamma"] * r.step / (1 - a["gamma"]))


def test_train_options_and_sets_override_the_recipe():
    a = _train_args("--mission", "s5", "--seed", "3", "--env-steps", "1000", "--set",
                    "beta_cap=0.2")
    assert (a.seed, a.env_steps, a.minutes, a.beta_cap, a.actor_frame) == \
        (3, 1000, None, 0.2, "body")
    assert a.out is None  # the run folder's policy.pt
    # training keeps the airspeed as sent unless told; eval's world flies it over the ground
    assert a.speed == "air"
    assert _train_args("--mission", "s3", "--minutes", "1", "--speed", "ground").speed == "ground"


@pytest.mark.parametrize("algo", list(ALGOS))
def test_no_learner_writes_into_the_package_by_default(algo):
    assert algo_module(algo).Args().out is None
