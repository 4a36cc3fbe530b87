"""Checkpoint format: round trip, exact resume, and every way a checkpoint can be bad."""

import copy

import numpy as np
import pytest
import torch

from mcddpg_args import small_args
from uavbridge.cli import main
from uavbridge.errors import CheckpointError, UserError
from uavbridge.mission import load_mission, parse_mission, resolve_mission_path
from uavbridge.policies.checkpoint import FORMAT, load_policy, read_checkpoint
from uavbridge.policies.mcddpg import train
from uavbridge.policies.nets import actor_net
from uavbridge.policies.replay import ReplayBuffer
from uavbridge.sim.dynamics import DYNAMICS_VERSION
from uavbridge.sim.obs_spec import spec_dict


def test_round_trip(ckpt):
    m = load_mission("s3")
    actor, meta = load_policy(ckpt, m)
    torch.manual_seed(0)
    ref = actor_net([32, 32])
    x = torch.randn(7, 3, 81)
    assert torch.equal(actor(x), ref(x))
    assert meta["mission"] == "s3" and meta["mission_hash"] == m.content_hash
    assert meta["obs_spec"] == spec_dict()
    assert meta["action_spec"]["dim"] == 2
    for k in ("algo", "args", "env_steps", "wall_time_s", "eval", "git_rev", "created"):
        assert k in meta


def test_replay_buffer_round_trip():
    rng = np.random.default_rng(0)
    b = ReplayBuffer(10, 2, 81, 4)
    for _ in range(3):
        n = 4
        b.add(obs=rng.random((n, 2, 81)), state=rng.random((n, 4)), act=rng.random((n, 2, 2)),
              rew=rng.random((n, 2)), next_obs=rng.random((n, 2, 81)),
              next_state=rng.random((n, 4)), force=rng.random((n, 2, 2)), term=np.zeros(n))
    assert b.size == 10 and b.pos == 2
    c = ReplayBuffer(10, 2, 81, 4)
    c.load_state_dict(b.state_dict())
    for k in b.data:
        assert np.array_equal(b.data[k], c.data[k])


def test_exact_resume(tmp_path):
    """512 + 512 env-steps with a resume in between == 1024 straight."""
    a = small_args(tmp_path / "a", env_steps=1024)
    train(a)
    b = small_args(tmp_path / "b", env_steps=512)
    train(b)
    b2 = small_args(tmp_path / "b", env_steps=1024, resume=str(tmp_path / "b" / "run"))
    out = train(b2)
    assert out["env_steps"] == 1024
    ra = torch.load(tmp_path / "a" / "run" / "resume.pt", weights_only=True)
    rb = torch.load(tmp_path / "b" / "run" / "resume.pt", weights_only=True)
    for net in ("actor", "critic", "actor_t", "critic_t"):
        for k in ra[net]:
            assert torch.equal(ra[net][k], rb[net][k]), (net, k)
    assert ra["ddp"] == rb["ddp"]
    assert ra["counters"]["updates"] == rb["counters"]["updates"]
    assert torch.equal(ra["buffer"]["obs"], rb["buffer"]["obs"])


def test_resume_mismatch(tmp_path):
    train(small_args(tmp_path, env_steps=256))
    with pytest.raises(CheckpointError, match="--envs"):
        train(small_args(tmp_path, env_steps=512, envs=4, resume=str(tmp_path / "run")))
    with pytest.raises(CheckpointError, match="no resume checkpoint"):
        train(small_args(tmp_path, env_steps=512, resume=str(tmp_path / "nowhere")))
    # a resume.pt whose numpy RNG state is not the shared JSON layout cannot continue exactly
    R = torch.load(tmp_path / "run" / "resume.pt", weights_only=True)
    R["rng"] = {"bit_generator": "PCG64"}
    torch.save(R, tmp_path / "run" / "resume.pt")
    with pytest.raises(CheckpointError, match="older layout"):
        train(small_args(tmp_path, env_steps=512, resume=str(tmp_path / "run")))


# -- bad checkpoints ----------------------------------------------------------------------
def _blob(ckpt):
    return torch.load(ckpt, weights_only=True)


def _write(path, blob):
    torch.save(blob, path)
    return path


class Evil:  # weights_only refuses to unpickle this
    pass


def _cases(ckpt, tmp_path):
    good = _blob(ckpt)
    raw = ckpt.read_bytes()
    cases = {}
    cases["missing"] = (tmp_path / "nope.pt", "no such policy file")
    p = tmp_path / "trunc.pt"
    p.write_bytes(raw[: len(raw) // 2])
    cases["truncated"] = (p, "not a readable policy checkpoint")
    p = tmp_path / "garbage.pt"
    p.write_bytes(b"\x00garbage" * 50)
    cases["garbage"] = (p, "not a readable policy checkpoint")
    p = tmp_path / "empty.pt"
    p.write_bytes(b"")
    cases["empty"] = (p, "not a readable policy checkpoint")
    cases["pickle"] = (_write(tmp_path / "evil.pt", {"format": FORMAT, "x": Evil()}),
                       "not a readable policy checkpoint")
    cases["list"] = (_write(tmp_path / "list.pt", [1, 2, 3]), "not a uavbridge policy")
    cases["weights only"] = (_write(tmp_path / "sd.pt", good["actor"]), "not a uavbridge policy")
    b = copy.deepcopy(good); b["format_version"] = 99
    cases["version"] = (_write(tmp_path / "ver.pt", b), "format version 99")
    b = copy.deepcopy(good); del b["meta"]["mission_hash"]
    cases["no hash"] = (_write(tmp_path / "nohash.pt", b), "lacks 'mission_hash'")
    b = copy.deepcopy(good); b["meta"]["mission"] = "s4"
    cases["other mission"] = (_write(tmp_path / "s4m.pt", b), "trained for mission 's4'")
    b = copy.deepcopy(good); b["meta"]["flight_hash"] = "0" * 64
    cases["changed mission"] = (_write(tmp_path / "hash.pt", b), "changed since training")
    b = copy.deepcopy(good); del b["meta"]["flight_hash"]; b["meta"]["mission_hash"] = "0" * 64
    cases["changed mission, old format"] = (_write(tmp_path / "hash0.pt", b),
                                            "changed since training")
    b = copy.deepcopy(good); b["meta"]["obs_spec"]["version"] = 0
    cases["obs version"] = (_write(tmp_path / "obsv.pt", b), "observation spec v0")
    b = copy.deepcopy(good); b["meta"]["obs_spec"]["fields"][3] = "own.bogus"
    cases["obs fields"] = (_write(tmp_path / "obsf.pt", b), "observation fields differ")
    b = copy.deepcopy(good); b["meta"]["action_spec"]["dim"] = 3
    cases["action"] = (_write(tmp_path / "act.pt", b), "action spec")
    b = copy.deepcopy(good); b["meta"]["actor_layers"] = [81, 64, 2]
    cases["layers"] = (_write(tmp_path / "lay.pt", b), "do not fit")
    b = copy.deepcopy(good); b["meta"]["actor_layers"] = [80, 32, 32, 2]
    cases["bad layers"] = (_write(tmp_path / "lay2.pt", b), "bad actor layer sizes")
    b = copy.deepcopy(good); b["actor"]["0.weight"][0, 0] = float("nan")
    cases["nan"] = (_write(tmp_path / "nan.pt", b), "NaN")
    b = copy.deepcopy(good); b["meta"]["dynamics_version"] = DYNAMICS_VERSION + 1
    cases["dynamics"] = (_write(tmp_path / "dyn.pt", b),
                         f"env dynamics v{DYNAMICS_VERSION + 1}")
    return cases


CASES = ["missing", "truncated", "garbage", "empty", "pickle", "list", "weights only",
         "version", "no hash", "other mission", "changed mission", "changed mission, old format",
         "obs version", "obs fields",
         "action", "layers", "bad layers", "nan", "dynamics"]


@pytest.mark.parametrize("case", CASES)
def test_bad_checkpoint_raises(ckpt, tmp_path, case):
    path, msg = _cases(ckpt, tmp_path)[case]
    with pytest.raises(CheckpointError, match=msg):
        load_policy(path, load_mission("s3"))


@pytest.mark.parametrize("case", CASES)
def test_bad_checkpoint_cli_exit_2(ckpt, tmp_path, case, capsys):
    path, msg = _cases(ckpt, tmp_path)[case]
    rc = main(["eval", "--policy", str(path), "--mission", "s3", "--episodes", "2"])
    cap = capsys.readouterr()
    assert rc == 2
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and msg in lines[0] and "Traceback" not in cap.err
    assert cap.out == ""


def test_mission_mismatch_without_mission_flag(ckpt, capsys):
    """Without --mission the checkpoint's own mission is flown; with another, exit 2."""
    assert main(["eval", "--policy", str(ckpt), "--episodes", "2"]) == 0
    capsys.readouterr()
    assert main(["eval", "--policy", str(ckpt), "--mission", "s4", "--episodes", "2"]) == 2
    assert "trained for mission 's3'" in capsys.readouterr().err


def test_edited_mission_file_is_refused(ckpt, tmp_path, capsys):
    text = resolve_mission_path("s3").read_text().replace("max_steps: 200", "max_steps: 150")
    p = tmp_path / "s3.yaml"
    p.write_text(text)
    assert parse_mission(text).name == "s3"
    assert main(["eval", "--policy", str(ckpt), "--mission", str(p), "--episodes", "2"]) == 2
    assert "changed since training" in capsys.readouterr().err


def test_dynamics_version_recorded_and_checked(ckpt, monkeypatch):
    """A checkpoint names the env dynamics it was trained on; one from before that was
    recorded reads as version 1, and any other version than the code's is refused."""
    from uavbridge.policies import compat  # where the check lives (torch-free, .onnx too)
    m = load_mission("s3")
    assert read_checkpoint(ckpt)["meta"]["dynamics_version"] == DYNAMICS_VERSION
    old = _blob(ckpt)
    del old["meta"]["dynamics_version"]
    old_path = _write(ckpt.parent / "unversioned.pt", old)
    monkeypatch.setattr(compat, "DYNAMICS_VERSION", 1)
    load_policy(old_path, m)
    monkeypatch.setattr(compat, "DYNAMICS_VERSION", 2)
    with pytest.raises(CheckpointError, match="env dynamics v1, this uavbridge simulates v2"):
        load_policy(old_path, m)
    with pytest.raises(CheckpointError, match="env dynamics"):
        load_policy(old_path, m, strict_mission=False)  # flying any mission: still refused


def test_read_checkpoint_has_structure(ckpt):
    blob = read_checkpoint(ckpt)
    assert set(blob) == {"format", "format_version", "actor", "meta"}


def test_cli_resume_uses_the_runs_arguments(tmp_path, capsys):
    train(small_args(tmp_path, env_steps=256))
    rc = main(["train", "--resume", str(tmp_path / "run"), "--env-steps", "512",
               "--no-progress", "--json"])
    assert rc == 0
    import json
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["env_steps"] == 512
    assert main(["train", "--resume", str(tmp_path / "nothing"), "--env-steps", "512"]) == 2
    assert "not a training run folder" in capsys.readouterr().err


def test_checkpoint_records_the_revision_the_run_started_on(tmp_path, monkeypatch):
    """HEAD may move while a run trains: the checkpoint names the code
    the process started with, not the commit that happened to be HEAD when it was written."""
    from uavbridge.policies import checkpoint, runlog
    revs = iter(["rev-at-start", "rev-later", "rev-later", "rev-later"])
    monkeypatch.setattr(runlog, "git_revision", lambda: next(revs))
    monkeypatch.setattr(checkpoint, "git_revision", lambda: "rev-later")
    train(small_args(tmp_path))
    assert read_checkpoint(tmp_path / "p.pt")["meta"]["git_rev"] == "rev-at-start"


def test_field_change_keeps_checkpoint_loadable(ckpt):
    """The apf field is training-only: tuning it must not strand trained actors; any
    other change to the mission must still refuse them."""
    m = load_mission("s3")
    tuned = m.model_copy(update={"apf": m.apf.model_copy(update={"repulsion": 0.05})})
    assert tuned.content_hash != m.content_hash and tuned.flight_hash == m.flight_hash
    load_policy(ckpt, tuned)
    harder = m.model_copy(update={"task": m.task.model_copy(update={"hold_steps": 9})})
    with pytest.raises(CheckpointError, match="changed since training"):
        load_policy(ckpt, harder)
    # A checkpoint from before flight_hash existed is held to the whole mission's hash.
    old = _blob(ckpt)
    del old["meta"]["flight_hash"]
    old_path = _write(ckpt.parent / "old-format.pt", old)
    load_policy(old_path, m)
    with pytest.raises(CheckpointError, match="changed since training"):
        load_policy(old_path, tuned)


@pytest.mark.parametrize("name", ["s1", "s2", "s3", "s4", "s5"])
def test_shipped_policy_flies_its_packaged_mission(name):
    # a mission edit that changes its flight hash strands the shipped actor: this catches
    # one that was not retrained
    from uavbridge.policies.checkpoint import POLICIES_DIR
    actor, meta = load_policy(POLICIES_DIR / f"{name}.pt", load_mission(name))
    assert meta["mission"] == name


def test_init_actor_starts_training_from_a_policy(tmp_path, ckpt):
    # no update before learning_starts: the resume state's actor is the checkpoint's
    a = small_args(tmp_path, env_steps=48, learning_starts=10_000, init_actor=str(ckpt),
                   fidelity="env")
    train(a)
    got = torch.load(tmp_path / "run" / "resume.pt", weights_only=True)["actor"]
    want = read_checkpoint(ckpt)["actor"]
    assert all(torch.equal(got[k], want[k]) for k in want)
    bad = small_args(tmp_path / "b", env_steps=48, init_actor=str(ckpt), actor_hidden=[16, 16])
    with pytest.raises(UserError, match="not this run's"):
        train(bad)


def test_anchor_holds_a_fine_tune_near_its_starting_actor(tmp_path, ckpt):
    """``anchor``: the same run, the same updates, ends with actions nearer the starting
    actor's the stronger the pull; without ``init_actor`` it is refused."""
    from uavbridge.sim.obs_spec import OBS_DIM
    init = actor_net([32, 32])
    init.load_state_dict(read_checkpoint(ckpt)["actor"])
    o = torch.randn(512, OBS_DIM, generator=torch.Generator().manual_seed(3))
    drift = {}
    for k in (0.0, 50.0):
        a = small_args(tmp_path / str(k), env_steps=1024, init_actor=str(ckpt), anchor=k,
                       fidelity="env", beta="1", lr_actor=3e-3)
        train(a, log=lambda *x: None)
        final = actor_net([32, 32])
        final.load_state_dict(torch.load(tmp_path / str(k) / "run" / "final_actor.pt",
                                         weights_only=True))
        with torch.no_grad():
            drift[k] = float((final(o) - init(o)).abs().mean())
    assert drift[0.0] > 0.02 and drift[50.0] < 0.3 * drift[0.0], drift
    with pytest.raises(UserError, match="anchor"):
        train(small_args(tmp_path / "n", anchor=1.0))
