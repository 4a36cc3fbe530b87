"""Failure semantics of the mission (``rewards.on_failure``, ``rewards.failure_penalty``) and
the point-mass vehicle (``uav.model``): hashes, the env's rewards and ends, and that the
env's penalty is MCDDPG's former ``fail_value`` target."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from mcddpg_args import unpriced_s3

from uavbridge.cli import main
from uavbridge.errors import MissionError, UserError
from uavbridge.mission import MISSIONS_DIR, load_mission, parse_mission
from uavbridge.policies.critics import td_target
from uavbridge.policies.mappo import Args as MappoArgs
from uavbridge.sim.env import UavEnv
from uavbridge.sim.vehicle import (
    S_PSI, S_V, S_X, S_Y, STATE_DIM, action_to_setpoint, pack_limits, step_point_mass,
)

S3 = (MISSIONS_DIR / "s3.yaml").read_text()
FAIL_LINES = (
    "  on_failure: end       # a fixed wing that hits something is lost (docs/design.md)\n"
    "  failure_penalty: -9.9 # step·γ/(1−γ) at γ 0.99: failing never beats flying on\n")


def test_failure_fields_at_their_defaults_leave_both_hashes_alone():
    assert FAIL_LINES in S3
    bare = parse_mission(S3.replace(FAIL_LINES, ""))
    spelled = parse_mission(S3.replace(FAIL_LINES, "  on_failure: end\n  failure_penalty: 0\n"))
    priced, s3 = parse_mission(S3), load_mission("s3")
    assert spelled.content_hash == bare.content_hash == s3.legacy_content_hash
    assert priced.content_hash != bare.content_hash
    assert priced.flight_hash == bare.flight_hash  # training-only: checkpoints still load
    pm = parse_mission(S3.replace("uav:\n", "uav:\n  model: point_mass\n"))
    fw = parse_mission(S3.replace("uav:\n", "uav:\n  model: fixed_wing\n"))
    assert fw.content_hash == priced.content_hash and fw.flight_hash == priced.flight_hash
    assert pm.flight_hash != priced.flight_hash


def test_a_penalty_needs_failures_that_end():
    with pytest.raises(MissionError, match=r"rewards.failure_penalty: only an episode"):
        parse_mission(S3.replace("on_failure: end ", "on_failure: continue "), "s3c.yaml")
    with pytest.raises(MissionError, match=r"rewards.failure_penalty"):
        parse_mission(S3.replace("failure_penalty: -9.9", "failure_penalty: 1"))


def _rollout(mission, steps=200, E=16):
    env = UavEnv(mission, num_envs=E, seed=5, with_force=False, shield=False)  # failures wanted
    rng = np.random.default_rng(3)
    out = []
    for _ in range(steps):
        a = rng.uniform(-1, 1, (E, env.num_uavs, 2)).astype(np.float32)
        _, r, d, info = env.step(a)
        out.append((r.copy(), d.copy(), {k: v.copy() for k, v in info.items()
                                         if k in ("success", "collision", "out_of_bounds",
                                                  "truncated", "steps")}))
    return out


def test_the_penalty_is_paid_by_every_uav_at_a_failed_end_and_nowhere_else(tmp_path):
    priced, plain = _rollout("s3"), _rollout(unpriced_s3(tmp_path))
    fails = 0
    for (r1, d1, i1), (r0, d0, _) in zip(priced, plain):
        assert np.array_equal(d1, d0)  # the same episodes: only the reward moves
        failed = d1 & (i1["collision"] | i1["out_of_bounds"])
        fails += int(failed.sum())
        np.testing.assert_allclose(r1 - r0, np.where(failed, -9.9, 0.0)[:, None] + 0 * r0,
                                   atol=1e-5)
    assert fails > 0


def test_the_penalty_is_the_fail_value_target():
    """fail_value bootstrapped a failed end from γ^m·step/(1−γ); the env's penalty γ·step/(1−γ)
    in the last reward of an m-step sum (weight γ^(m−1)) gives the same target."""
    g, step, m = 0.99, -0.1, 3
    penalty = g * step / (1 - g)
    assert math.isclose(penalty, load_mission("s3").rewards.failure_penalty)
    torch.manual_seed(0)
    B, N = 64, 3
    fail = (torch.rand(B) < 0.3).float()
    b = {"rew": torch.randn(B, N), "disc": torch.full((B,), g ** m), "term": fail, "fail": fail}
    q = torch.randn(B, N)
    with_fail_value = td_target(b, q, step / (1 - g))
    b_env = dict(b, rew=b["rew"] + (g ** (m - 1) * penalty * fail)[:, None])
    torch.testing.assert_close(td_target(b_env, q, None), with_fail_value)


def test_continue_runs_through_failures_to_the_step_limit(tmp_path):
    path = tmp_path / "s3c.yaml"
    path.write_text(S3.replace(FAIL_LINES, "  on_failure: continue\n"))
    steps, hits, paid = _rollout(str(path)), 0, 0
    for r, d, info in steps:
        assert not (d & ~info["truncated"] & ~info["success"]).any()
        hit = info["collision"] & ~d  # a collision, and the episode goes on
        hits += int(hit.sum())
        paid += int((r[hit].min(axis=1) <= -0.1 - 1.0 + 1e-5).sum())  # step + collision
    assert hits > 0 and paid > 0.5 * hits  # (a first detection's +1 may offset one)
    assert all(s == 200 for r, d, info in steps for s in info["steps"][d & info["truncated"]])


def test_fail_value_is_refused_where_the_env_prices_failure(tmp_path):
    with pytest.raises(UserError, match="already prices a failure"):
        MappoArgs(mission="s3", env_steps=1, fail_value=True).prepare()
    with pytest.raises(UserError, match="no episode ends on a failure"):
        MappoArgs(mission="p3", env_steps=1, fail_value=True).prepare()
    MappoArgs(mission=unpriced_s3(tmp_path), env_steps=1, fail_value=True).prepare()


# -- the point mass --------------------------------------------------------------------
P3 = load_mission("p3")
LIM = pack_limits(P3.uav, P3.world.metres_per_unit)
DT = P3.world.dt


def _fly(s, ax, ay, n):
    for _ in range(n):
        psi, v = action_to_setpoint(ax, ay, s[S_PSI], LIM)
        step_point_mass(s, psi, v, 60.0, LIM, DT)


def test_point_mass_is_holonomic_accel_limited_and_keeps_heading_when_stopped():
    s = np.zeros(STATE_DIM)
    s[S_PSI] = 1.0
    _fly(s, 0.0, 0.0, 3)  # at rest, no command: stays, keeps ψ
    assert s[S_V] == 0.0 and s[S_PSI] == 1.0 and s[S_X] == s[S_Y] == 0.0
    _fly(s, 1.0, 0.0, 1)  # east: the speed grows by max_accel·dt, ψ = velocity direction
    assert math.isclose(s[S_V], P3.uav.max_accel * DT) and s[S_PSI] == 0.0
    _fly(s, 1.0, 0.0, 100)
    assert math.isclose(s[S_V], P3.uav.max_speed)  # never above max_speed
    _fly(s, -1.0, 0.0, 1)  # reverse: no turn-rate limit, it brakes along its velocity
    assert abs(s[S_PSI]) < 1e-12 and math.isclose(s[S_V], P3.uav.max_speed - P3.uav.max_accel * DT)
    _fly(s, -1.0, 0.0, 100)
    assert math.isclose(s[S_V], P3.uav.max_speed) and math.isclose(abs(s[S_PSI]), math.pi)
    _fly(s, 0.0, 0.0, 100)  # |a| = 0: commanded speed 0, it stops and keeps ψ
    assert s[S_V] < 1e-9 and math.isclose(abs(s[S_PSI]), math.pi)


def test_point_mass_world_keeps_the_observation_and_runs_on_collisions():
    env = UavEnv("p3", num_envs=4, seed=0, with_force=False)
    assert env.obs.shape == (4, 3, 81)
    assert np.all(env.uav[:, :, S_V] == 0.0)  # spawned at rest
    _, _, done, info = env.step(np.zeros((4, 3, 2), np.float32))
    assert not done.any()


def test_sitl_refuses_point_mass_missions(capsys):
    assert main(["sitl", "--mission", "p3", "--n", "3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "env only" in err[0]
