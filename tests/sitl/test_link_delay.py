"""The SITL's link delay (uavbridge/sitl/link_delay.py): a client's setpoint acts
SIM_SP_DELAY_MS + U(0, SIM_SP_JITTER_MS) after it arrives, as the env draws it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavbridge.sim.realism_params import Q_DIM, Q_JITTER, Q_SP_DELAY
from uavbridge.sim.vehicle import S_PSI
from uavbridge.sitl.link_delay import SetpointDelay
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.server import Sitl


def _delay(delay_s: float, jitter_s: float = 0.0, n: int = 1) -> SetpointDelay:
    q = np.zeros((n, Q_DIM))
    q[:, Q_SP_DELAY], q[:, Q_JITTER] = delay_s, jitter_s
    d = SetpointDelay(q, 0.02)
    d.reset((1, 0, 0), np.zeros((n, 8)))
    return d


def _acting(d: SetpointDelay, sps: list, client) -> list:
    return [d(np.array([sp], float), np.array([client])).copy()[0, 0] for sp in sps]


def test_a_clients_setpoint_acts_after_the_delay():
    d = _delay(0.1)
    a = _acting(d, [[0, 10, 50]] * 3 + [[1, 10, 50]] * 10, True)
    # the first setpoint waits 5 ticks too (the vehicle's own state acts until then: zeros
    # here), the change at tick 3 acts at tick 8
    assert a[:5] == [0.0] * 5 and a[8] == 1.0 and a[7] == 0.0


def test_no_delay_and_the_autopilots_own_setpoints_act_at_once():
    assert _acting(_delay(0.0), [[0, 1, 0], [2, 1, 0], [3, 1, 0]], True) == [0.0, 2.0, 3.0]
    assert _acting(_delay(0.5), [[0, 1, 0], [2, 1, 0], [3, 1, 0]], False) == [0.0, 2.0, 3.0]


def test_jitter_keeps_the_order_of_the_setpoints():
    d = _delay(0.05, jitter_s=0.2)
    a = _acting(d, [[float(k), 1, 0] for k in range(40)] + [[39.0, 1, 0]] * 20, True)
    assert a == sorted(a) and a[-1] == 39.0  # never an older one after a newer one
    assert len(set(a)) < 40  # and some are overtaken within one tick


def _heading_trace(delay_ms: float, ticks: int = 150) -> np.ndarray:
    s = Sitl(SitlOptions(n=1, fidelity="real", wind=0.0, gusts=0.0, start="air", gcs_port=0,
                         api_port_base=0, local_port_base=0, tracker_port=0))
    ph = s.phys
    assert ph.set_param(0, "SIM_SP_DELAY_MS", delay_ms)
    assert ph.set_param(0, "SIM_SP_JITTER_MS", 0.0)
    ph.set_param(0, "SIM_GPS_NOISE", 0.0)
    ph.guided_hold(0, True, accel_mps2=9.81)  # bank up to 45°
    ph.settle(ph.states[:, 2].copy())  # a new episode: the delay line starts on the state
    sp = np.zeros((1, 3))
    psi0 = float(ph.states[0, S_PSI])
    sp[0] = psi0, ph.states[0, 4], ph.states[0, 2]
    flying, client = np.ones(1, np.bool_), np.ones(1, np.bool_)
    out = []
    for k in range(ticks):
        if k == 50:
            sp[0, 0] = psi0 + math.pi / 2
        ph.step(sp, flying, client, False, ph.states[:, 2].copy())
        out.append(float(ph.states[0, S_PSI]))
    return np.unwrap(np.array(out))


def test_the_sitl_vehicle_answers_a_delayed_setpoint_later_by_the_delay():
    t0, t3 = _heading_trace(0.0), _heading_trace(300.0)  # 300 ms: 15 ticks at 50 Hz
    assert np.ptp(t0) > 0.5  # it turned
    assert t3[50 + 15:] == pytest.approx(t0[50:-15], abs=1e-9)
    assert t3[50:50 + 15] == pytest.approx(t0[:1].repeat(15), abs=1e-3)  # still straight
