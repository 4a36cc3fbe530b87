import math

import numpy as np
import torch
from uavbridge.sim import apf, world
from uavbridge.sim.params import pack
from uavbridge.sim.vehicle import S_PSI, S_V, STATE_DIM

from uavbridge.mission import load_mission


def test_q_f_values():
    F = torch.tensor([[2.0, 0.0]])
    assert torch.allclose(apf.q_f(F, torch.tensor([[1.0, 0.0]])), torch.tensor([0.0]), atol=1e-5)
    assert torch.allclose(apf.q_f(F, torch.tensor([[-1.0, 0.0]])), torch.tensor([-4.0]), atol=1e-5)
    assert torch.allclose(apf.q_f(F, torch.tensor([[0.0, 0.3]])), torch.tensor([-2.0]), atol=1e-5)


def test_q_f_gradient_turns_the_action_toward_f():
    rng = np.random.default_rng(0)
    F = torch.tensor(rng.normal(size=(256, 2)), dtype=torch.float32)
    a = torch.tensor(rng.uniform(-1, 1, (256, 2)), dtype=torch.float32, requires_grad=True)
    cos0 = torch.nn.functional.cosine_similarity(a, F).detach()
    apf.q_f(F, a).sum().backward()
    a2 = a.detach() + 1e-3 * a.grad  # a small ascent step
    cos1 = torch.nn.functional.cosine_similarity(a2, F)
    moved = (cos0 < 0.999)
    assert (cos1[moved] > cos0[moved]).all()


def _force(mission, uav_xy, tgt_xy, obst=(), heading=0.0):
    pk = pack(mission)
    N, T = len(uav_xy), len(tgt_xy)
    uav = np.zeros((N, STATE_DIM))
    uav[:, :2] = uav_xy
    uav[:, S_PSI] = heading
    uav[:, S_V] = mission.uav.min_speed
    tgt = np.zeros((T, STATE_DIM))
    tgt[:, :2] = tgt_xy
    ob = np.array(obst, float).reshape(-1, 3)
    d_ut, d_uu, g_uo = np.zeros((N, T)), np.zeros((N, N)), np.zeros((N, len(ob)))
    kin, tv = np.zeros((N, 4)), np.zeros((T, 2))
    ok_u, ok_t, ok_o = np.ones(N, bool), np.ones(T, bool), np.ones(len(ob), bool)
    near = np.zeros(N, np.int64)
    world.geometry(uav, ok_u, tgt, ok_t, ob, ok_o, pk.P, d_ut, d_uu, g_uo, near,
                   np.zeros(T, np.int64), kin, tv)
    out = np.zeros((N, 2))
    apf.apf_force(uav, ok_u, tgt, ok_t, ob, ok_o, pk.P, d_ut, d_uu, g_uo, near, kin, tv,
                  np.zeros(N, np.int64), np.zeros(N), np.zeros(N, np.int64),
                  np.zeros(T, np.int64), np.zeros(N * T), np.zeros(N * T, np.int64), out)
    return out


M = load_mission("s3")


def test_far_uav_is_attracted_toward_the_target():
    f = _force(M, [(0.0, -0.5)], [(0.0, 0.5)])[0]   # clear of bounds and obstacles
    assert f[1] > 0.9 * np.linalg.norm(f)       # nearly straight at it
    assert math.isclose(np.linalg.norm(f), 1.0, rel_tol=1e-6)  # saturated: full speed


def test_on_the_ring_the_field_is_tangential():
    r = 0.5 * (M.task.ring.inner + M.task.ring.outer)
    f = _force(M, [(r, 0.0)], [(0.0, 0.0)])[0]
    assert abs(f[0]) < 1e-6 and f[1] > 0      # counter-clockwise orbit


def test_obstacle_ahead_repels():
    free = _force(M, [(0.0, -0.5)], [(0.0, 0.5)])[0]
    near = _force(M, [(0.0, -0.5)], [(0.0, 0.5)], obst=[(0.0, -0.3, 0.1)])[0]
    assert near[1] < free[1]                  # pushed back, away from the obstacle


def test_neighbours_repel_each_other():
    f = _force(M, [(-0.05, -0.5), (0.05, -0.5), (0.9, 0.9)], [(0.0, 0.5)])
    assert f[0, 0] < 0 < f[1, 0]


def test_bounds_repel():
    f = _force(M, [(0.98, 0.0)], [(0.98, 0.5)])[0]
    assert f[0] < 0


def test_apf_action_is_bounded_and_aligned():
    F = np.array([[[3.0, 4.0], [0.3, 0.0]]], np.float32)
    a = apf.apf_action(F)
    assert np.allclose(a[0, 0], [0.6, 0.8]) and np.allclose(a[0, 1], [0.3, 0.0])


def test_arrival_offset_moves_like_an_orbiting_ring_mate():
    """A UAV in transit is slotted where it would be on the orbit now: its tangent point,
    turned back by the orbit's rate times its time to get there. Flying that tangent at
    full speed, its virtual bearing therefore advances at the orbit's rate, like a UAV
    already on the circle; on the ring it is its own offset."""
    r_c, r_out, vmax, s_orbit = 0.2, 0.28, 0.08, 0.725
    omega, ivmax = s_orbit * vmax / r_c, 1.0 / vmax
    assert apf._arrival_offset(0.1, 0.2, 1.0, r_c, omega, ivmax, r_out) == (0.1, 0.2)
    for sd in (1.0, -1.0):
        p = np.array([0.9, 0.0])
        a = math.acos(r_c / 0.9)
        tp = r_c * np.array([math.cos(a), sd * math.sin(a)])  # the tangent point
        u = (tp - p) / np.linalg.norm(tp - p)
        b0 = math.atan2(*apf._arrival_offset(*p, sd, r_c, omega, ivmax, r_out)[::-1])
        dt = 2.0
        p1 = p + u * vmax * dt
        b1 = math.atan2(*apf._arrival_offset(*p1, sd, r_c, omega, ivmax, r_out)[::-1])
        assert math.isclose(b1 - b0, sd * omega * dt, rel_tol=1e-6)
