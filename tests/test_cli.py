import json
import subprocess
import sys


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


def test_sim_json_deterministic():
    a = run("sim", "--mission", "s3", "--episodes", "6", "--seed", "4", "--json").stdout
    b = run("sim", "--mission", "s3", "--episodes", "6", "--seed", "4", "--json").stdout
    assert a == b


def test_user_errors_exit_2_without_traceback(tmp_path):
    for args in (["sim", "--mission", "nope"], ["sim", "--episodes", "0"],
                 ["sim", "--mission", "s3", "--episodes", "1", "--png",
                  str(tmp_path / "no" / "dir" / "x.png")]):
        r = run(*args)
        assert r.returncode == 2, (args, r.stderr)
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
