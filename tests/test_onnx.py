"""ONNX export and the torch-free actor: the same actions as the torch actor on recorded
observations (every shipped policy, both actor frames), the metadata it carries, and bad
input refused with one line and exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

pytest.importorskip("onnxruntime")
pytest.importorskip("onnxscript")

from uavbridge.sitl.thread import free_udp_port  # noqa: E402
from uavbridge.cli import main  # noqa: E402
from uavbridge.mission import load_mission  # noqa: E402
from uavbridge.policies.checkpoint import (  # noqa: E402
    POLICIES_DIR,
    checkpoint_meta,
    load_policy,
    save_checkpoint,
)
from uavbridge.policies.nets import actor_net  # noqa: E402
from uavbridge.policies.onnx_actor import META_KEY, load_onnx_actor  # noqa: E402
from uavbridge.policies.onnx_export import export_onnx  # noqa: E402
from uavbridge.sim.env import UavEnv  # noqa: E402
from uavbridge.sim.obs_spec import OBS_DIM  # noqa: E402

SHIPPED = sorted(p.name for p in POLICIES_DIR.glob("s*.pt"))
pytestmark = pytest.mark.xdist_group("onnx")  # one worker exports the models (``exported``)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Every shipped policy and an untrained one of each actor frame, exported once."""
    d = tmp_path_factory.mktemp("onnx")
    out = {}
    for name in SHIPPED:
        out[name] = (POLICIES_DIR / name, d / name.replace(".pt", ".onnx"))
    m = load_mission("s3")
    for frame in ("world", "body"):
        torch.manual_seed(1)
        pt = d / f"s3_{frame}.pt"
        save_checkpoint(pt, actor_net([32, 32], frame),
                        checkpoint_meta(m, "mcddpg", {}, [OBS_DIM, 32, 32, 2], 0, 0.0, None,
                                        actor_frame=frame))
        out[pt.name] = (pt, d / f"s3_{frame}.onnx")
    for pt, onnx_path in out.values():
        export_onnx(pt, onnx_path)
    return out


def recorded_obs(mission, actor, E=16, steps=60) -> np.ndarray:
    """Observations the policy itself meets: E worlds flown for ``steps`` decisions."""
    env = UavEnv(mission, num_envs=E, seed=7)
    obs, rec = env.obs, []
    with torch.no_grad():
        for _ in range(steps):
            rec.append(obs.reshape(-1, OBS_DIM).copy())
            obs, *_ = env.step(actor(torch.from_numpy(obs)).numpy())
    return np.concatenate(rec)


def test_every_shipped_policy_and_both_frames_are_covered(exported):
    frames = {json.loads(__import__("onnx").load(str(o)).metadata_props[0].value)["meta"]
              .get("actor_frame", "world") for _, o in exported.values()}
    assert frames == {"world", "body"} and len(SHIPPED) >= 5


@pytest.mark.parametrize("name", SHIPPED + ["s3_world.pt", "s3_body.pt"])
def test_onnx_actions_equal_the_torch_actor(exported, name):
    pt, onnx_path = exported[name]
    meta = torch.load(pt, weights_only=True)["meta"]
    mission = load_mission(meta["mission"])
    actor, _ = load_policy(pt, mission)
    ox, ometa = load_onnx_actor(onnx_path, mission)
    assert ometa == meta  # the whole checkpoint metadata travels with the model
    obs = recorded_obs(mission, actor)
    with torch.no_grad():
        want = actor(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(ox(obs), want, atol=1e-5, rtol=0)
    for n in (1, mission.uav.count, 100):  # any number of vehicles in one call
        np.testing.assert_allclose(ox(obs[:n]), want[:n], atol=1e-5, rtol=0)


def test_plain_metadata_fields(exported):
    import onnx
    pt, onnx_path = exported["s5.pt"]
    props = {p.key: p.value for p in onnx.load(str(onnx_path)).metadata_props}
    meta = torch.load(pt, weights_only=True)["meta"]
    assert props["mission"] == "s5" and props["actor_frame"] == "body"
    assert props["flight_hash"] == meta["flight_hash"]
    assert props["mission_hash"] == meta["mission_hash"]
    assert props["obs_spec_version"] == str(meta["obs_spec"]["version"])


def test_export_command(tmp_path, capsys):
    out = tmp_path / "s4.onnx"
    assert main(["export", "s4.pt", "--onnx", str(out)]) == 0
    assert out.stat().st_size > 1000 and "s4" in capsys.readouterr().out
    assert main(["export", "s4.pt", "--onnx", str(tmp_path / "s4.bin")]) == 2
    assert main(["export", "nope.pt", "--onnx", str(out)]) == 2


def _model_with_input(path, meta_json: str, dim: int):
    """A valid ONNX model whose input has ``dim`` features, carrying ``meta_json``."""
    import onnx
    from onnx import TensorProto, helper
    w = helper.make_tensor("w", TensorProto.FLOAT, [dim, 2], np.zeros(dim * 2).tolist())
    g = helper.make_graph([helper.make_node("MatMul", ["obs", "w"], ["action"])], "g",
                          [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["n", dim])],
                          [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["n", 2])],
                          [w])
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 18)])
    m.ir_version = 10
    if meta_json:
        p = m.metadata_props.add()
        p.key, p.value = META_KEY, meta_json
    onnx.save_model(m, str(path))


def _fly_error(policy, capsys, *extra) -> str:
    # the policy is checked before any vehicle is waited for: no SITL needed
    rc = main(["fly", "--policy", str(policy), "--connect",
               f"udpin:127.0.0.1:{free_udp_port()}", "--heartbeat-timeout", "0.5", *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    return err[0]


def test_bad_onnx_policies_are_one_line_errors(exported, tmp_path, capsys):
    import onnx
    _, s4 = exported["s4.pt"]
    meta_json = onnx.load(str(s4)).metadata_props[0].value
    assert "trained for mission 's4'" in _fly_error(s4, capsys, "--mission", "s3")
    changed = tmp_path / "s4.yaml"
    changed.write_text((POLICIES_DIR.parent / "missions" / "s4.yaml").read_text()
                       .replace("hold_steps: 5", "hold_steps: 6"))
    assert "changed since training" in _fly_error(s4, capsys, "--mission", str(changed))
    wrong = tmp_path / "wrong.onnx"
    _model_with_input(wrong, meta_json, OBS_DIM - 1)
    assert f"expected [vehicles, {OBS_DIM}]" in _fly_error(wrong, capsys, "--mission", "s4")
    bare = tmp_path / "bare.onnx"
    _model_with_input(bare, "", OBS_DIM)
    assert "not a uavbridge policy" in _fly_error(bare, capsys, "--mission", "s4")
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    assert "not a readable ONNX model" in _fly_error(junk, capsys)
    assert "no such policy file" in _fly_error(tmp_path / "none.onnx", capsys)
    old = json.loads(meta_json)
    old["meta"]["obs_spec"]["version"] = 0
    stale = tmp_path / "stale.onnx"
    _model_with_input(stale, json.dumps(old), OBS_DIM)
    assert "observation spec v0" in _fly_error(stale, capsys, "--mission", "s4")
    old = json.loads(meta_json)
    old["meta"]["dynamics_version"] = -1
    _model_with_input(stale, json.dumps(old), OBS_DIM)
    assert "env dynamics v-1" in _fly_error(stale, capsys, "--mission", "s4")


def test_any_mission_lifts_only_the_mission_check(exported):
    _, s4 = exported["s4.pt"]
    actor, meta = load_onnx_actor(s4, load_mission("s3"), strict_mission=False)
    assert meta["mission"] == "s4" and actor(np.zeros((3, OBS_DIM), np.float32)).shape == (3, 2)
