import math

import numpy as np
import pytest
from uavbridge.sim import world
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import OBS_DIM, OWN, OWN_OFF, TGT_OFF, UAV_OFF, field_names, spec_dict
from uavbridge.sim.params import pack
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y, STATE_DIM


def rand_actions(env, rng):
    return rng.uniform(-1, 1, (env.num_envs, env.num_uavs, 2)).astype(np.float32)


def test_shapes(mission):
    env = UavEnv(mission, num_envs=3, seed=1)
    N = mission.uav.count
    obs = env.reset()
    assert obs.shape == (3, N, OBS_DIM) and obs.dtype == np.float32
    obs, r, d, info = env.step(np.zeros((3, N, 2), np.float32))
    assert r.shape == (3, N) and d.shape == (3,) and info["force"].shape == (3, N, 2)
    assert info["final_obs"].shape == obs.shape
    for k in ("success", "collision", "out_of_bounds", "truncated", "steps"):
        assert info[k].shape == (3,)
    assert env.state().shape == (3, env.state_dim)
    assert np.isfinite(obs).all() and np.isfinite(env.state()).all()


def test_spec_is_one_definition():
    names = field_names()
    assert len(names) == OBS_DIM == spec_dict()["dim"]
    assert names[OWN_OFF] == "own.x" and names[TGT_OFF] == "target0.present"
    assert names[UAV_OFF] == "uav0.present" and names[-1] == "obstacle3.radius"


def rollout(mission, E, seed, steps, action_seed=0):
    env = UavEnv(mission, num_envs=E, seed=seed)
    rng = np.random.default_rng(action_seed)
    acts = rng.uniform(-1, 1, (steps, 8, mission.uav.count, 2)).astype(np.float32)
    out = [env.obs[:1].copy()]
    for t in range(steps):
        a = np.zeros((E, mission.uav.count, 2), np.float32)
        a[: min(E, 8)] = acts[t, : min(E, 8)]
        obs, r, d, _ = env.step(a)
        out.append(np.concatenate([obs[:1], r[:1, :, None]], -1).copy())
    return out


def test_deterministic_and_batch_size_independent(mission):
    a = rollout(mission, 1, 5, 60)
    b = rollout(mission, 1, 5, 60)
    c = rollout(mission, 64, 5, 60)
    d = rollout(mission, 1, 6, 60)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, d, strict=True))


def test_partial_reset_touches_only_masked_envs(mission):
    env = UavEnv(mission, num_envs=4, seed=0)
    for _ in range(3):
        env.step(np.zeros((4, mission.uav.count, 2), np.float32))
    before = env.obs.copy()
    steps = env.steps.copy()
    obs = env.reset(np.array([False, True, False, False]))
    assert np.array_equal(obs[[0, 2, 3]], before[[0, 2, 3]])
    assert not np.array_equal(obs[1], before[1])
    assert list(env.steps) == [steps[0], 0, steps[2], steps[3]]


def test_reset_mask_shape_checked():
    env = UavEnv("s3", num_envs=2)
    with pytest.raises(ValueError, match="mask"):
        env.reset(np.ones(3, bool))


def test_bad_actions_rejected():
    env = UavEnv("s3", num_envs=2)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full((2, 3, 2), np.nan))


def test_auto_reset_and_final_obs():
    env = UavEnv("s3", num_envs=1, seed=0, shield=False)  # the shield would turn them back
    a = np.zeros((1, 3, 2), np.float32)
    a[..., 1] = -1.0  # full speed south: out of bounds soon
    for _ in range(200):
        prev = env.obs.copy()
        obs, r, d, info = env.step(a)
        if d[0]:
            break
    assert d[0] and info["out_of_bounds"][0] and not info["success"][0]
    assert env.steps[0] == 0                  # the env started its next episode
    assert not np.array_equal(info["final_obs"][0], obs[0])
    # one step after prev: the own state (the entity slots may re-sort as the UAV moves)
    own = slice(OWN_OFF, OWN_OFF + len(OWN))
    assert np.abs(info["final_obs"][0][:, own] - prev[0][:, own]).max() < 0.2
    assert (r[0] <= -1.0).any()               # out-of-bounds penalty paid


def test_collision_ends_episode_with_penalty():
    env = UavEnv("s3", num_envs=1, seed=0)
    env.uav[0, 1, [S_X, S_Y, S_PSI]] = env.uav[0, 0, [S_X, S_Y, S_PSI]]
    env.uav[0, 1, S_V] = env.uav[0, 0, S_V]
    a = np.zeros((1, 3, 2), np.float32)
    a[0, :, 1] = 0.5
    obs, r, d, info = env.step(a)
    assert d[0] and info["collision"][0] and not info["success"][0]
    p = env.mission.rewards
    assert p.failure_penalty < 0  # the team's episode ends: every UAV pays it
    assert math.isclose(r[0, 0], p.step + p.collision + p.failure_penalty, rel_tol=1e-6)
    bystander = p.step + p.failure_penalty
    assert math.isclose(r[0, 2], bystander, rel_tol=1e-6) or r[0, 2] > bystander


def _one_world(mission, uav_xy, tgt_xy, obst=()):
    pk = pack(mission)
    N, T = len(uav_xy), len(tgt_xy)
    uav = np.zeros((N, STATE_DIM))
    uav[:, :2] = uav_xy
    uav[:, S_V] = mission.uav.min_speed
    tgt = np.zeros((T, STATE_DIM))
    tgt[:, :2] = tgt_xy
    ob = np.array(obst, float).reshape(-1, 3)
    tabs = dict(d_ut=np.zeros((N, T)), d_uu=np.zeros((N, N)), g_uo=np.zeros((N, len(ob))),
                near=np.zeros(N, np.int64), fill=np.zeros(T, np.int64), kin=np.zeros((N, 4)),
                tv=np.zeros((T, 2)))
    ok_u, ok_t, ok_o = np.ones(N, bool), np.ones(T, bool), np.ones(len(ob), bool)
    world.geometry(uav, ok_u, tgt, ok_t, ob, ok_o, pk.P, *tabs.values())
    return pk, uav, tgt, ob, ok_u, ok_t, ok_o, tabs


def ring_points(c, r, angles_deg):
    return [(c[0] + r * math.cos(math.radians(a)), c[1] + r * math.sin(math.radians(a)))
            for a in angles_deg]


@pytest.mark.parametrize("angles,ok", [
    ((0, 120, 240), True),
    ((10, 125, 250), True),     # gaps 115°, 125°, 120° ≥ 95°
    ((0, 60, 180), False),      # a 60° gap
    ((0, 120), False),          # only two in the ring (third is far away)
])
def test_success_geometry_encircle(angles, ok):
    from uavbridge.mission import load_mission
    m = load_mission("s3")
    r = 0.5 * (m.task.ring.inner + m.task.ring.outer)
    pts = ring_points((0.1, 0.3), r, angles) + [(0.1, -0.7)] * (3 - len(angles))
    pk, uav, tgt, ob, ok_u, ok_t, ok_o, t = _one_world(m, pts, [(0.1, 0.3)])
    bear = np.zeros(3)
    assert world.formation_holds(uav, ok_u, tgt, ok_t, pk.P, t["d_ut"], t["near"], t["fill"],
                                 bear) == ok


def test_success_geometry_two_targets_counts_nearest():
    from uavbridge.mission import load_mission
    m = load_mission("s4")
    r = 0.2
    a = ring_points((-0.5, 0.3), r, (0, 120, 240))
    b = ring_points((0.5, 0.3), r, (0, 120, 240))
    pk, uav, tgt, *_rest, t = _one_world(m, a + b, [(-0.5, 0.3), (0.5, 0.3)])
    args = (np.ones(6, bool), tgt, np.ones(2, bool), pk.P, t["d_ut"], t["near"], t["fill"],
            np.zeros(6))
    assert world.formation_holds(uav, *args)
    # move one UAV of target B onto target A's ring: 4 vs 2 → not a formation
    pk, uav, tgt, *_rest, t = _one_world(m, a + ring_points((-0.5, 0.3), r, (60,)) + b[1:],
                                         [(-0.5, 0.3), (0.5, 0.3)])
    assert not world.formation_holds(uav, np.ones(6, bool), tgt, np.ones(2, bool), pk.P,
                                     t["d_ut"], t["near"], t["fill"], np.zeros(6))


def test_success_needs_hold_steps_and_pays_completion():
    env = UavEnv("s2", num_envs=1, seed=3, fidelity="env")  # static target
    m = env.mission
    c = env.tgt[0, 0, :2].copy()
    r = 0.5 * (m.task.ring.inner + m.task.ring.outer)
    env.obst_ok[0] = False                    # nothing in the way
    for i, a in enumerate((0, 120, 240)):
        env.uav[0, i, :2] = ring_points(c, r, (a,))[0]
    # fly the orbit: tangent (counter-clockwise) at minimum speed
    ok_step = None
    for t in range(m.task.hold_steps + 3):
        rel = env.uav[0, :, :2] - c
        tang = np.stack([-rel[:, 1], rel[:, 0]], -1)
        tang /= np.linalg.norm(tang, axis=1, keepdims=True)
        obs, rew, d, info = env.step((tang * 0.01)[None].astype(np.float32))
        if d[0]:
            ok_step = t + 1
            break
    assert info["success"][0] and ok_step == m.task.hold_steps
    assert info["steps"][0] == m.task.hold_steps
    assert (rew[0] >= m.rewards.task_completion + m.rewards.step - 1e-6).all()


def test_detection_reward_once_per_target():
    env = UavEnv("s2", num_envs=1, seed=3)
    c = env.tgt[0, 0, :2].copy()
    env.obst_ok[0] = False
    env.uav[0, :, :2] = [[c[0] - 0.4, c[1]], [c[0] - 0.45, c[1] - 0.3], [c[0] + 0.45, c[1] - 0.3]]
    env.uav[0, :, S_PSI] = [0.0, math.pi / 2, math.pi / 2]   # UAV 0 looks at the target
    a = np.zeros((1, 3, 2), np.float32)
    a[0, 0] = (0.01, 0.0)
    a[0, 1:] = (0.0, 0.01)
    _, r1, _, _ = env.step(a)
    _, r2, _, _ = env.step(a)
    p = env.mission.rewards
    assert math.isclose(r1[0, 0], p.step + p.target_detection, rel_tol=1e-6)
    assert math.isclose(r2[0, 0], p.step, rel_tol=1e-6)
    assert math.isclose(r1[0, 2], p.step, rel_tol=1e-6)    # too far


def test_obs_fields_match_the_state():
    env = UavEnv("s4", num_envs=2, seed=0, fidelity="env")
    m = env.mission
    L = m.extent
    o = env.obs[1, 2]
    u, t = env.uav[1, 2], env.tgt[1]
    assert math.isclose(o[OWN_OFF], u[S_X] / L, abs_tol=1e-6)
    assert math.isclose(o[OWN_OFF + 2], math.cos(u[S_PSI]), abs_tol=1e-6)
    d = np.linalg.norm(t[:, :2] - u[:2], axis=1)
    j = int(np.argmin(d))
    assert o[TGT_OFF] == 1.0
    assert math.isclose(o[TGT_OFF + 1], (t[j, S_X] - u[S_X]) / L, abs_tol=1e-6)
    assert math.isclose(o[TGT_OFF + 3], d.min() / L, abs_tol=1e-6)
    # s4 has 2 targets: the third target slot is absent and all zero
    third = TGT_OFF + 2 * 8
    assert (o[third:third + 8] == 0).all()
    # neighbours sorted nearest first
    dists = o[UAV_OFF + 3:UAV_OFF + 4 * 6:6]
    assert (np.diff(dists) >= 0).all()


def test_kinematic_limits_hold_in_env(mission):
    env = UavEnv(mission, num_envs=16, seed=2)
    rng = np.random.default_rng(0)
    lim_v = (mission.uav.min_speed, mission.uav.max_speed)
    for _ in range(50):
        env.step(rand_actions(env, rng))
        v = env.uav[..., S_V]
        assert (v >= lim_v[0] - 1e-12).all() and (v <= lim_v[1] + 1e-12).all()


def test_random_policy_fails_apf_does_better():
    from uavbridge.sim.rollout import apf_policy, evaluate, random_policy

    from uavbridge.mission import load_mission
    m = load_mission("s3")
    rnd = evaluate(m, random_policy(0), 64, seed=11, fidelity="env")
    apf = evaluate(m, apf_policy, 64, seed=11, fidelity="env")
    assert rnd.success_rate < 0.05
    assert apf.success_rate > 0.5 and apf.success_rate > rnd.success_rate + 0.4


def test_without_force_same_episodes_zero_force():
    rng = np.random.default_rng(1)
    a, b = UavEnv("s4", num_envs=4, seed=9, with_force=True), UavEnv("s4", num_envs=4, seed=9)
    for _ in range(40):
        act = rand_actions(a, rng)
        oa, ra, da, ia = a.step(act)
        ob, rb, db, ib = b.step(act)
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(da, db)
    assert np.abs(a.force).sum() > 0 and not b.force.any()


def _target_paths(mission, episodes=60, steps=200):
    """[episodes, steps, T, 2] target positions, flown by the SITL's world."""
    from uavbridge.sitl.world import World

    paths = []
    for ep in range(episodes):
        w = World(mission, mission.uav.count, seed=7, env=0, episode=ep)
        path = []
        for _ in range(steps):
            path.append(w.tgt[:, :2].copy())
            w.move_targets()
        paths.append(path)
    return np.array(paths)


def _min_target_gap(mission, episodes=60, steps=200):
    p = _target_paths(mission, episodes, steps)
    d = p[:, :, :, None] - p[:, :, None, :]
    dist = np.hypot(d[..., 0], d[..., 1]) + np.eye(p.shape[2]) * 9.0
    return dist.min(axis=(1, 2, 3))


@pytest.mark.parametrize("name", ["s4", "s5"])
def test_targets_stay_in_their_region(name):
    """The separation push never carries a target out of its motion region: near a bound
    its ring would leave the world."""
    from uavbridge.mission import load_mission

    m = load_mission(name)
    r = m.targets.motion.region
    p = _target_paths(m)
    assert p[..., 0].min() >= r.x.min - 1e-9 and p[..., 0].max() <= r.x.max + 1e-9
    assert p[..., 1].min() >= r.y.min - 1e-9 and p[..., 1].max() <= r.y.max + 1e-9


@pytest.mark.parametrize("name", ["s4", "s5"])
def test_targets_keep_their_separation(name):
    """Targets nearer than the mission's ``separation`` steer apart: they settle no nearer
    than about two thirds of it (about two ring radii, so every ring can be flown);
    without it they drive through each other."""
    from uavbridge.mission import load_mission

    m = load_mission(name)
    sep = m.targets.motion.separation
    assert sep, "the mission sets no separation"
    with_sep = _min_target_gap(m)
    assert np.percentile(with_sep, 5) >= 0.66 * sep and with_sep.min() >= 0.6 * sep, \
        (with_sep.min(), sep)
    motion = m.targets.motion.model_copy(update={"separation": None})
    free = _min_target_gap(m.model_copy(update={"targets": m.targets.model_copy(
        update={"motion": motion})}))
    assert np.percentile(free, 25) < 0.55 * sep
