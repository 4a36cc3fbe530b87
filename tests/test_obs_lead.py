"""The observation led over the sensor and link delays (``sim/obs_lead.py``): what it
predicts, when the env applies it, and that the bridge applies the same one."""

import numpy as np
import pytest
from calm import calm_mission
from uavbridge.bridge.worldview import WorldView
from uavbridge.mission import load_mission
from uavbridge.mission_realism import Sensors
from uavbridge.sim.env import UavEnv, world_lead
from uavbridge.sim.obs_lead import expected_lead, lead_observation, parse_lead
from uavbridge.sim.obs_spec import field_names
from uavbridge.sim.params import P_L, P_UAV_VMAX
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y

M = load_mission("s4")
NAMES = field_names()
IX = {n: i for i, n in enumerate(NAMES)}


def _scale(env):
    return float(env.packed.P[P_L]), float(env.packed.P[P_UAV_VMAX])


def test_the_lead_is_the_middle_of_the_delays_and_the_response_lag():
    own, sp = expected_lead(Sensors())
    # GPS lag 100–250 ms, half of a 5 Hz fix period, setpoint delay 0–250 ms, half of 50 ms jitter
    assert sp == pytest.approx(0.125 + 0.025)
    assert own == pytest.approx(0.175 + 0.1 + 0.15)
    lag = 0.55 + 0.5 * M.world.dt  # roll time constant 0.3–0.8 s, half a decision
    assert world_lead(M, "real", False) == pytest.approx((own + lag, sp))
    assert world_lead(M, "real", True) == pytest.approx((lag, 0.0))  # nominal: the airframe's
    assert world_lead(M, "env", False) == (0.0, 0.0)   # the ideal step answers at once
    assert world_lead(M, "real", False, 0.3) == pytest.approx((0.3, sp))
    assert world_lead(M, "real", True, 0.3) == (0.3, 0.0)
    fixed = calm_mission("s4")  # roll τ 0.5 s on ArduPilot, 0.4 s on PX4; no GPS noise
    assert world_lead(fixed, "real", True)[0] == pytest.approx(0.5 + 0.25)
    assert world_lead(fixed, "real", True, profile="px4")[0] == pytest.approx(0.4 + 0.25)
    assert UavEnv(fixed, nominal=True, profile="px4").lead == pytest.approx((0.65, 0.0))
    assert UavEnv(load_mission("p3")).lead == (0.0, 0.0)  # a point mass has the ideal step
    assert world_lead(load_mission("p3"), "real", False) == (0.0, 0.0)  # and says so


@pytest.mark.parametrize("bad", ["soon", "-0.1", "3", "nan"])
def test_a_bad_lead_is_refused(bad):
    with pytest.raises(ValueError, match="lead must be auto, off or 0–2 seconds"):
        parse_lead(bad)
    assert parse_lead("auto") is None and parse_lead("off") == 0.0 and parse_lead("0.4") == 0.4


def test_the_lead_predicts_one_ideal_step_of_straight_flight():
    """On the ideal step a UAV flying straight at constant speed moves by v·dt: its
    observation led by dt is (up to the slots' re-sorting and the hold counter) the next one."""
    env = UavEnv(M, num_envs=32, seed=5, fidelity="env", shield=False)
    assert env.lead == (0.0, 0.0)
    obs = env.reset()

    def ahead(o):  # full speed along the current heading
        return np.stack([o[..., IX["own.cos_psi"]], o[..., IX["own.sin_psi"]]], -1)

    live = np.ones(env.num_envs, bool)  # no episode ended (a restart is not straight flight)
    for _ in range(8):  # until the speed has settled at its maximum
        obs, _, done, _ = env.step(ahead(obs))
        live &= ~done
    obs = obs.copy()
    nxt, _, done, _ = env.step(ahead(obs))
    live &= ~done
    assert live.sum() >= 4
    obs, nxt = obs[live], nxt[live]
    assert np.allclose(obs[..., IX["own.speed"]], 1.0)
    led = obs.copy()
    lead_observation(led, *_scale(env), M.world.dt, M.world.dt)
    assert np.abs(nxt[..., IX["own.y"]] - obs[..., IX["own.y"]]).min() > 1e-2  # it moved
    for f in ("own.x", "own.y", "own.wall_xmin", "own.wall_xmax", "own.wall_ymin",
              "own.wall_ymax"):
        np.testing.assert_allclose(led[..., IX[f]], nxt[..., IX[f]], atol=1e-5, err_msg=f)


def test_in_wind_the_own_state_is_led_along_its_track():
    """Given the GPS's ground velocity the own position moves along it, not the nose."""
    o = np.zeros((2, len(NAMES)), np.float32)
    o[:, IX["own.cos_psi"]], o[:, IX["own.speed"]] = 1.0, 0.5   # nose east, half speed
    o[:, IX["obstacle0.present"]], o[:, IX["obstacle0.dx"]] = 1.0, 0.2
    o[:, IX["obstacle0.gap"]] = 0.15
    vel = np.array([[0.0, 0.04], [0.03, 0.03]])  # u/s: north (a crosswind), north-east
    led = o.copy()
    lead_observation(led, 1.0, 0.08, 1.0, 0.0, vel=vel)
    np.testing.assert_allclose(led[:, IX["own.x"]], vel[:, 0], atol=1e-7)
    np.testing.assert_allclose(led[:, IX["own.y"]], vel[:, 1], atol=1e-7)
    np.testing.assert_allclose(led[:, IX["obstacle0.dx"]], 0.2 - vel[:, 0], atol=1e-7)
    gap = 0.15 + np.hypot(0.2 - vel[:, 0], vel[:, 1]) - 0.2
    np.testing.assert_allclose(led[:, IX["obstacle0.gap"]], gap, atol=1e-6)
    nose = o.copy()
    lead_observation(nose, 1.0, 0.08, 1.0, 0.0)  # no ground velocity: heading × speed
    assert nose[0, IX["own.x"]] == pytest.approx(0.04) and nose[0, IX["own.y"]] == 0.0


def test_the_env_leads_what_it_would_otherwise_observe():
    """Same seed, same actions: the led env's observations (reset, step, the final one of a
    finished episode) are the unled env's, led — the world itself does not change."""
    led_env = UavEnv(M, num_envs=6, seed=9, shield=False)
    raw_env = UavEnv(M, num_envs=6, seed=9, shield=False, lead=0.0)
    assert led_env.lead[0] > 1.0 and raw_env.lead == (0.0, 0.0)
    scale = (*_scale(led_env), *led_env.lead)

    def check(a, b, vel=None):
        b = b.copy()
        lead_observation(b, *scale, vel=raw_env._real.kin if vel is None else vel)
        np.testing.assert_allclose(a, b, atol=1e-6)

    check(led_env.obs, raw_env.obs)
    assert np.abs(led_env.obs - raw_env.obs).max() > 1e-3
    rng = np.random.default_rng(0)
    ended = 0
    for t in range(60):
        a = rng.uniform(-1, 1, (6, M.uav.count, 2)).astype(np.float32)
        o1, _, d1, i1 = led_env.step(a)
        o2, _, d2, i2 = raw_env.step(a)
        assert np.array_equal(d1, d2) and np.array_equal(led_env.uav, raw_env.uav)
        check(o1, o2)
        if d1.any():
            ended += int(d1.sum())
            # a finished episode's last observation: along its heading (the reset took its
            # ground velocity)
            fin = i2["final_obs"][d2].copy()
            lead_observation(fin, *scale)
            np.testing.assert_allclose(i1["final_obs"][d1], fin, atol=1e-6)
        if t == 30:  # a partial reset leads only the envs it restarts
            mask = np.arange(6) % 2 == 0
            check(led_env.reset(mask), raw_env.reset(mask))
    assert ended > 0


def test_the_bridge_view_leads_its_observation_as_the_env_does():
    view = WorldView(M)
    rng = np.random.default_rng(3)
    n = M.uav.count
    view.uav[:, S_X], view.uav[:, S_Y] = rng.uniform(-0.5, 0.5, (2, n))
    view.uav[:, S_PSI], view.uav[:, S_V] = rng.uniform(-3, 3, n), M.uav.max_speed
    view.kin[:, :2] = rng.uniform(-1, 1, (n, 2)) * M.uav.max_speed  # ground velocity
    view.uav_ok[:] = True
    view.geometry()
    raw = view.observe(0).copy()
    view.set_lead(world_lead(M, "real", False))
    view.geometry()
    led = view.observe(0).copy()
    want = raw.copy()
    lead_observation(want, float(view.pk.P[P_L]), float(view.pk.P[P_UAV_VMAX]),
                     *world_lead(M, "real", False), vel=view.kin)
    np.testing.assert_array_equal(led, want)
    assert np.abs(led - raw).max() > 1e-3


@pytest.mark.parametrize("flag,own", [("auto", 1.225), ("off", 0.0), ("0.3", 0.3)])
def test_eval_reports_the_lead_it_flew(flag, own, capsys):
    import json

    from uavbridge.cli import main
    assert main(["eval", "--policy", "random", "--mission", "s4", "--episodes", "2",
                 "--lead", flag, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["lead"] == pytest.approx(own)
    assert main(["sim", "--policy", "random", "--mission", "s4", "--episodes", "1",
                 "--nominal", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["lead"] == pytest.approx(0.8)  # response lag only
    assert main(["eval", "--policy", "random", "--mission", "p3", "--episodes", "1",
                 "--json"]) == 0  # a point mass: its one step, nothing to lead over
    d = json.loads(capsys.readouterr().out)
    assert (d["fidelity"], d["lead"]) == ("env", 0.0), d


@pytest.mark.parametrize("cmd", [["eval", "--policy", "random", "--episodes", "1"],
                                 ["train", "--minutes", "1"],
                                 ["fly", "--policy", "apf", "--heartbeat-timeout", "0.1"]])
def test_a_bad_lead_flag_is_one_line_and_exit_2(cmd, capsys):
    from uavbridge.cli import main
    assert main([*cmd, "--lead", "soon"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--lead must be auto, off or 0–2 seconds" in err[0], err
