"""The safety shield (sim/shield.py): on hand-made worlds, in the env, on the command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uavbridge.mission import load_mission
from uavbridge.sim.params import P_SH_HORIZON, P_SHIELD, P_UAV_R, P_XMAX, pack
from uavbridge.sim.rollout import evaluate, random_policy
from uavbridge.sim.shield import KN_DIM, ideal_model, shield_batch
from uavbridge.sim.vehicle import L_VMAX, S_PSI, S_V, S_X, S_Y, STATE_DIM, step_one

M = load_mission("s4")
PK = pack(M)
R2 = 2 * PK.P[P_UAV_R]
SQ0, SK0 = ideal_model()
KIN0 = np.zeros((8, KN_DIM))  # the ideal step's model does not read it


def world(rows):
    """UAV states from (x, y, ψ) rows at max speed."""
    uav = np.zeros((len(rows), STATE_DIM))
    for i, (x, y, psi) in enumerate(rows):
        uav[i, S_X], uav[i, S_Y], uav[i, S_PSI], uav[i, S_V] = x, y, psi, PK.uav_lim[L_VMAX]
    return uav


def fly(uav, obst, steps, shield, age=None):
    """Every UAV commands its current heading at max speed; → (smallest UAV–UAV distance,
    smallest obstacle gap, left the bounds, steps the shield acted)."""
    P = PK.P.copy()
    P[P_SHIELD] = float(shield)
    n = len(uav)
    ok, obst_ok = np.ones(n, bool), np.ones(len(obst), bool)
    age = np.zeros(n) if age is None else age
    act, dpsi, dv = np.zeros(n, bool), np.zeros(n), np.zeros(n)
    d_min, g_min, out, acted = math.inf, math.inf, False, 0
    for _ in range(steps):
        cmd = np.stack([uav[:, S_PSI], np.full(n, PK.uav_lim[L_VMAX])], 1)
        shield_batch(uav, KIN0, ok, age, obst, obst_ok, P, PK.uav_lim, SQ0, SK0, cmd, act, dpsi,
                     dv)
        acted += int(act.any())
        for i in range(n):
            step_one(uav[i], cmd[i, 0], cmd[i, 1], M.world.altitude, PK.uav_lim, M.world.dt)
        if n > 1:
            d_min = min(d_min, float(np.hypot(*(uav[0, :2] - uav[1, :2]))))
        for x, y, r in obst:
            g_min = min(g_min, float(np.hypot(uav[0, S_X] - x, uav[0, S_Y] - y) - r
                                     - PK.P[P_UAV_R]))
        b = M.world.bounds
        out |= not (b.x.min <= uav[0, S_X] <= b.x.max and b.y.min <= uav[0, S_Y] <= b.y.max)
    return d_min, g_min, out, acted


NO_OBST = np.zeros((0, 3))


def test_head_on_pair_is_turned_apart():
    d_off, *_ = fly(world([(-0.3, 0.0, 0.0), (0.3, 0.0, math.pi)]), NO_OBST, 12, False)
    d_on, _, _, acted = fly(world([(-0.3, 0.0, 0.0), (0.3, 0.0, math.pi)]), NO_OBST, 12, True)
    assert d_off < R2 <= d_on and acted > 0


def test_stale_neighbour_is_given_more_room():
    """A pass at a gap the fresh shield accepts is widened when the neighbour's data is old."""
    rows = [(-0.3, 0.0, 0.0), (0.3, 0.09, math.pi)]  # they pass 0.09 apart (2r = 0.07)
    d_fresh, *_ = fly(world(rows), NO_OBST, 12, True)
    d_stale, *_ = fly(world(rows), NO_OBST, 12, True, age=np.array([0.0, 1.0]))
    assert R2 <= d_fresh < d_stale


def test_uav_aimed_at_a_bound_turns_back_in_time():
    x0 = PK.P[P_XMAX] - 0.2
    assert fly(world([(x0, 0.0, 0.0)]), NO_OBST, 40, False)[2]
    _, _, out, acted = fly(world([(x0, 0.0, 0.0)]), NO_OBST, 40, True)
    assert not out and acted > 0


def test_uav_aimed_at_an_obstacle_misses_it():
    obst = np.array([[0.0, 0.0, 0.1]])
    row = [(-0.35, 0.01, 0.0)]
    assert fly(world(row), obst, 16, False)[1] < 0
    _, gap, out, acted = fly(world(row), obst, 16, True)
    assert gap >= 0 and not out and acted > 0


def test_safe_command_passes_unchanged():
    uav = world([(0.0, 0.0, 0.3), (0.0, 0.6, -2.0)])
    cmd = np.array([[0.5, 0.05], [-1.9, 0.06]])
    want = cmd.copy()
    act, dpsi, dv = np.ones(2, bool), np.ones(2), np.ones(2)
    shield_batch(uav, KIN0, np.ones(2, bool), np.zeros(2), NO_OBST, np.zeros(0, bool), PK.P,
                 PK.uav_lim, SQ0, SK0, cmd, act, dpsi, dv)
    assert (cmd == want).all() and not act.any() and not dpsi.any() and not dv.any()


def test_shield_lowers_random_policy_crashes_in_the_env():
    # the ideal step, which the shield's ideal-turn model predicts
    off = evaluate(M, random_policy(0), 64, seed=3, shield=False, fidelity="env")
    on = evaluate(M, random_policy(0), 64, seed=3, shield=True, fidelity="env")
    assert not off.shield and off.shield_rate == 0.0 and off.shield_dpsi_deg is None
    crash_off = off.collision_rate + off.out_of_bounds_rate
    crash_on = on.collision_rate + on.out_of_bounds_rate
    assert crash_on < 0.5 * crash_off
    assert 0 < on.shield_rate <= 1 and 0 < on.shield_dpsi_deg <= 180 and on.shield_dv_mps >= 0


def test_env_info_reports_the_shield():
    from uavbridge.sim.env import UavEnv
    for shield in (False, True):
        env = UavEnv("s4", num_envs=4, seed=1, shield=shield)
        a = np.ones((4, env.num_uavs, 2), np.float32)  # everyone north-east, flat out
        seen = False
        for _ in range(60):
            _, _, _, info = env.step(a)
            assert info["shield_active"].shape == (4, env.num_uavs)
            seen |= bool(info["shield_active"].any())
            assert (info["shield_dpsi"][~info["shield_active"]] == 0).all()
        assert seen == shield


@pytest.mark.parametrize("shield", ["on", "off"])
def test_cli_shield_flag_and_json(shield, capsys):
    from uavbridge.cli import main
    assert main(["sim", "--mission", "s4", "--policy", "random", "--episodes", "8",
                 "--shield", shield, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["shield"] is (shield == "on")
    assert {"shield_rate", "shield_dpsi_deg", "shield_dv_mps"} <= d.keys()
    assert (d["shield_rate"] > 0) is (shield == "on")
    assert main(["eval", "--policy", "random", "--episodes", "4", "--shield", shield]) == 0
    assert f"shield         {shield}" in capsys.readouterr().out


def test_cli_bad_shield_value_is_one_line(capsys):
    from uavbridge.cli import main
    assert main(["sim", "--episodes", "1", "--shield", "maybe"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--shield" in err[0]


def _fly_realistic(wind_mps: float, turn_deg: float, seconds: float):
    """One nominal realistic vehicle (sim/fleet.py at 50 Hz) in a steady west wind, told to
    turn ``turn_deg`` from heading 0 at mid speed; → (its track every 0.1 s, the shield's
    plan of the same command, flown from the vehicle's first state)."""
    from uavbridge.sim.airframe import A_PHI, A_VGX, A_VGY, AF_DIM
    from uavbridge.sim.fleet import RealisticFleet
    from uavbridge.sim.guidance import guided_law
    from uavbridge.sim.realism_params import Q_WIND_DIR, Q_WIND_SPD
    from uavbridge.sim.shield import (
        KN_PHI, KN_PSI_SP, KN_V_SP, KN_VAIR, KN_VX, KN_VY, SHIELD_STEP_S, _plan, realistic_model,
    )
    mpu = M.world.metres_per_unit
    fl = RealisticFleet(M, 1, nominal=True)
    fl.lo[Q_WIND_SPD] = fl.hi[Q_WIND_SPD] = wind_mps / mpu
    fl.lo[Q_WIND_DIR] = fl.hi[Q_WIND_DIR] = math.radians(270.0)  # from the west
    v = 0.5 * (PK.uav_lim[L_VMAX] + PK.uav_lim[0])
    fl.reset(np.array([[0.0, 0.0, M.world.altitude, 0.0, v]]))
    s0 = fl.state[0].copy()
    cmd = np.array([[math.radians(turn_deg), v, M.world.altitude]])
    fl.law[0], fl.accel[0] = guided_law(M, "ardupilot")  # as the bridge's setpoint is flown
    per = int(round(SHIELD_STEP_S / fl.h))
    steps = int(round(seconds / SHIELD_STEP_S))
    track = [s0[:2].copy()]
    for _ in range(steps):
        for _ in range(per):
            fl.step(cmd)
        track.append(fl.state[0, :2].copy())
    sq, sk = realistic_model(M, "ardupilot", nominal=True)
    kin = np.zeros((1, KN_DIM))
    kin[0, KN_VX], kin[0, KN_VY], kin[0, KN_VAIR] = s0[A_VGX], s0[A_VGY], s0[S_V]
    kin[0, KN_PHI], kin[0, KN_PSI_SP], kin[0, KN_V_SP] = s0[A_PHI], cmd[0, 0], v
    plan = np.zeros((steps + 1, 2))
    _plan(0, cmd[0, 0], v, s0[None, :STATE_DIM].copy(), kin, sq, sk, np.zeros(AF_DIM), plan)
    return np.array(track), plan


@pytest.mark.parametrize("wind", [0.0, 5.0])
def test_realistic_plan_follows_the_realistic_vehicle(wind):
    # the plan is the vehicle's own guidance and airframe at 10 Hz, in its own wind
    # estimate: over the shield's horizon it stays within a metre of the 50 Hz flight,
    # where the ideal step's turn would be tens of metres off
    track, plan = _fly_realistic(wind, 90.0, PK.P[P_SH_HORIZON])
    err_m = np.hypot(*(track - plan).T).max() * M.world.metres_per_unit
    assert err_m < 1.0
    moved_m = np.hypot(*(track[-1] - track[0])) * M.world.metres_per_unit
    assert moved_m > 20.0  # it did fly somewhere


def test_realistic_shield_ends_the_experts_collisions_on_the_realistic_vehicle():
    # calm air, the airframe's response (roll lag, ArduPlane's heading controller): the
    # apf expert collides often without the shield, and about never with it
    from uavbridge.sim.rollout import apf_policy
    off = evaluate(M, apf_policy, 20, seed=3, shield=False, nominal=True)
    on = evaluate(M, apf_policy, 20, seed=3, shield=True, nominal=True)
    assert off.collision_rate >= 0.2
    assert on.collision_rate <= 0.25 * off.collision_rate


def test_growth_assumes_the_floor_where_the_air_is_calm_but_the_sensing_is_not():
    # calm air still leaves the latency's spread, the noise and the airframe's draw: the
    # separation grows as if gusts were at least GROW_FLOOR_MPS; nominal (exact, instant)
    # it does not grow; above the floor the mission's gusts decide
    from uavbridge.sim.realism_params import Q_GUST_SIG
    from uavbridge.sim.shield import GROW_FLOOR_MPS, GROW_SIGMAS, SK_GROW, realistic_model
    from uavbridge.mission import MISSIONS_DIR
    calm = load_mission(MISSIONS_DIR / "variants" / "s4_calm.yaml")
    mpu = calm.world.metres_per_unit
    _, sk = realistic_model(calm, "ardupilot")
    assert sk[SK_GROW] == pytest.approx(GROW_SIGMAS * GROW_FLOOR_MPS / mpu)
    _, sk_nom = realistic_model(calm, "ardupilot", nominal=True)
    assert sk_nom[SK_GROW] == 0.0
    sq, sk_gusty = realistic_model(M, "ardupilot")  # s4: gusts 1.2–2.4 m/s, middle 1.8
    assert sq[Q_GUST_SIG] * mpu > GROW_FLOOR_MPS
    assert sk_gusty[SK_GROW] == pytest.approx(GROW_SIGMAS * sq[Q_GUST_SIG])
