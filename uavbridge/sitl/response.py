"""How a vehicle flies a client's heading/speed (or velocity) setpoint: as the env does.

The env advances the shared model once per decision period ``τ = world.dt`` with
``step_one(τ)``: the heading turns at the *constant* rate that reaches the command at the
end of the period (clipped to the turn-rate / bank limits), the speed ramps linearly
(clipped to ``max_accel``), the position moves along the midpoint chord. Stepping the same
function at the SITL's 50 Hz instead (``step_one(1/50)``) is a different vehicle: it turns
at the full rate until the command is reached and then flies straight — up to 0.6 m and
2° off the env after one period (measured with ``tools/trace_diff.py``), which the policy
then amplifies.

So a guided setpoint starts a *period* of ``τ``: the end state is the env's
``step_one(s0, command, τ)``; the ticks in between fly the constant-rate arc toward it
(heading ``ψ0 + w·u``, speed ``v0 + a·u``, each tick a ``step_one(1/50)``), with the
arc's centimetre-level offset from the env's chord spread evenly over the period, and the
last tick lands exactly on the env's end state. A period restarts when the command
changes or ends (a held command then starts the next one, as the env's next step with the
same action does). Loiter, RTL, mission and position setpoints are untouched.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from uavbridge.sim.jit import jit
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y, STATE_DIM, step_one, wrap_angle


@jit
def shape_before(st, sp, mask, cmd, s1, par, n_done, active, lim, ticks, h):
    """Rewrite ``sp[i]`` (heading, speed, alt) of the vehicles in ``mask`` to this tick's
    point of their period; start a period where the command changed or the last one ended."""
    tau = ticks * h
    tmp = np.zeros(STATE_DIM)
    for i in range(st.shape[0]):
        if not mask[i]:
            active[i] = False
            continue
        new = (not active[i] or n_done[i] >= ticks or abs(wrap_angle(sp[i, 0] - cmd[i, 0])) > 1e-9
               or abs(sp[i, 1] - cmd[i, 1]) > 1e-12 or abs(sp[i, 2] - cmd[i, 2]) > 1e-9)
        if new:
            cmd[i, 0], cmd[i, 1], cmd[i, 2] = sp[i, 0], sp[i, 1], sp[i, 2]
            for d in range(STATE_DIM):
                s1[i, d] = st[i, d]
                tmp[d] = st[i, d]
            step_one(s1[i], sp[i, 0], sp[i, 1], sp[i, 2], lim, tau)  # the env's step
            w = s1[i, 5]
            a = (s1[i, S_V] - st[i, S_V]) / tau
            par[i, 0], par[i, 1] = w, a
            par[i, 4], par[i, 5] = st[i, S_PSI], st[i, S_V]
            for j in range(1, ticks + 1):  # the arc the ticks fly, to find its offset
                step_one(tmp, wrap_angle(par[i, 4] + w * j * h), par[i, 5] + a * j * h, sp[i, 2], lim, h)
            par[i, 2] = (s1[i, S_X] - tmp[S_X]) / ticks
            par[i, 3] = (s1[i, S_Y] - tmp[S_Y]) / ticks
            n_done[i] = 0
            active[i] = True
        u = (n_done[i] + 1) * h
        sp[i, 0] = wrap_angle(par[i, 4] + par[i, 0] * u)
        sp[i, 1] = par[i, 5] + par[i, 1] * u


@jit
def shape_after(st, mask, s1, par, n_done, ticks):
    """After the tick's ``step_batch``: spread the arc's offset; land on the env's end state."""
    for i in range(st.shape[0]):
        if not mask[i]:
            continue
        n_done[i] += 1
        if n_done[i] >= ticks:
            for d in range(STATE_DIM):
                st[i, d] = s1[i, d]
        else:
            st[i, S_X] += par[i, 2]
            st[i, S_Y] += par[i, 3]


class GuidedResponse(Protocol):
    """The seam for "the vehicle's response to a setpoint": the server calls ``before`` and
    ``after`` around every tick's ``step_batch`` for the vehicles in ``mask`` (flying on a
    client's heading/speed or velocity setpoint) and ``reset`` at a scenario reset. A
    response may rewrite this tick's guidance ``sp`` (before) and the stepped states (after)."""

    mask: np.ndarray

    def reset(self) -> None: ...
    def before(self, st: np.ndarray, sp: np.ndarray) -> None: ...
    def after(self, st: np.ndarray) -> None: ...


def make_response(kind: str, n: int, lim: np.ndarray, period_s: float,
                  tick_dt: float) -> GuidedResponse | None:
    """``--guided-response``: ``env`` (the env's step, below) or ``direct`` (None: the
    guidance setpoint is stepped at the tick rate as it is)."""
    return EnvStepResponse(n, lim, period_s, tick_dt) if kind == "env" else None


class EnvStepResponse:
    """Per-vehicle period state for :func:`shape_before` / :func:`shape_after`."""

    def __init__(self, n: int, lim: np.ndarray, period_s: float, tick_dt: float) -> None:
        self.lim, self.h = lim, tick_dt
        self.ticks = max(1, int(round(period_s / tick_dt)))
        self.cmd = np.zeros((n, 3))
        self.s1 = np.zeros((n, STATE_DIM))
        self.par = np.zeros((n, 6))
        self.n_done = np.zeros(n, np.int64)
        self.active = np.zeros(n, np.bool_)
        self.mask = np.zeros(n, np.bool_)

    def reset(self) -> None:
        self.active[:] = False
        self.mask[:] = False

    def before(self, st: np.ndarray, sp: np.ndarray) -> None:
        shape_before(st, sp, self.mask, self.cmd, self.s1, self.par, self.n_done, self.active,
                     self.lim, self.ticks, self.h)

    def after(self, st: np.ndarray) -> None:
        shape_after(st, self.mask, self.s1, self.par, self.n_done, self.ticks)
