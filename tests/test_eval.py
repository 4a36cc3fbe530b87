"""``uavbridge eval``: determinism, JSON keys, reference rows, policy-name resolution."""

import json
import shutil

from uavbridge.cli import main
from uavbridge.policies import checkpoint


def _json(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    return json.loads(out[0])


def test_eval_deterministic_json(ckpt, capsys):
    argv = ["eval", "--policy", str(ckpt), "--mission", "s3", "--episodes", "16", "--seed", "7",
            "--json"]
    a, b = _json(capsys, argv), _json(capsys, argv)
    assert a == b
    for k in ("success_rate", "avg_step_cost", "collision_rate", "episodes", "success_ci95",
              "mean_steps", "out_of_bounds_rate"):
        assert k in a
    assert a["episodes"] == 16
    c = _json(capsys, argv[:-3] + ["--seed", "8", "--json"])
    assert c["episodes"] == 16  # another seed: another episode set (figures may differ)


def test_reference_rows(capsys):
    apf = _json(capsys, ["eval", "--policy", "apf", "--mission", "s3", "--episodes", "64",
                         "--json"])
    rnd = _json(capsys, ["eval", "--policy", "random", "--mission", "s3", "--episodes", "64",
                         "--json"])
    assert apf["success_rate"] > rnd["success_rate"]
    assert main(["eval", "--policy", "apf", "--mission", "s3", "--episodes", "8"]) == 0
    text = capsys.readouterr().out
    assert "success rate" in text and "95% CI" in text and "avg step cost" in text


def test_bare_name_resolves_in_policies_dir(ckpt, tmp_path, monkeypatch, capsys):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    shutil.copy(ckpt, pkg / "zz_test.pt")
    monkeypatch.setattr(checkpoint, "POLICIES_DIR", pkg)
    monkeypatch.chdir(tmp_path)
    r = _json(capsys, ["eval", "--policy", "zz_test.pt", "--episodes", "4", "--json"])
    assert r["mission"] == "s3" and r["episodes"] == 4


def test_bad_arguments(capsys):
    assert main(["eval", "--policy", "apf", "--episodes", "0"]) == 2
    assert "--episodes" in capsys.readouterr().err
