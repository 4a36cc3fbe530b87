"""What the flight log gets per decision: the step record, Critic2 of the action sent,
every vehicle's and target's fix, and the 3-D scene (Foxglove SceneUpdate entities)."""

from __future__ import annotations

import math
import time

import numpy as np

from uavbridge.bridge.fleet import Fleet
from uavbridge.bridge.policy import critic2
from uavbridge.bridge.worldview import WorldView
from uavbridge.mavlink.geo import Geo, psi_to_yaw_deg
from uavbridge.mission import Mission
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y


def _r(x, nd):
    return round(float(x), nd) if math.isfinite(x) else None


class StepLog:
    def __init__(self, log, mission: Mission, view: WorldView, fleet: Fleet, geo: Geo) -> None:
        self.log, self.m, self.view, self.fleet, self.geo = log, mission, view, fleet, geo
        self.obstacles: list = []

    def write(self, k, t, t0, obs, act, hold, lat, outcome, sp, shield=None) -> None:
        """``shield``: which setpoints the safety shield changed (None: it is off)."""
        v, wall, log, n = self.view, time.monotonic(), self.log, self.view.N
        ua, ta = self.fleet.ages(t)
        log.write("/bridge/step", {
            "k": k, "t_vehicle": t - t0, "hold": hold, "outcome": outcome,
            "uav": v.uav[:, [S_X, S_Y, S_PSI, S_V]].round(6).tolist(), "uav_ok": v.uav_ok.tolist(),
            "tgt": v.tgt[:, [S_X, S_Y, S_PSI, S_V]].round(6).tolist(), "tgt_ok": v.tgt_ok.tolist(),
            "age_uav_s": [_r(a, 4) for a in ua],
            "age_tgt_s": [_r(a, 4) for a in ta],
            "obs": obs.round(6).tolist(), "force": v.force.round(5).tolist(),
            "action": None if act is None else act.round(6).tolist(),
            "setpoint": [[round(psi_to_yaw_deg(s[0]), 3), round(s[1] * self.geo.mpu, 3)] for s in sp],
            "latency_ms": lat,
            "shield_active": None if shield is None or act is None else shield.tolist(),
            "shield_dpsi_deg": None if shield is None or act is None else
            [round(math.degrees(x), 3) for x in v.shield_dpsi]}, wall)
        if act is not None:  # Critic2 of the action sent, on the APF force of this world
            q = critic2(v.force, act)
            ok = v.uav_ok
            log.write("/bridge/critic", {
                "k": k, "t_vehicle": t - t0,
                "force": [[round(float(x), 6) for x in v.force[i]] if ok[i] else None for i in range(n)],
                "force_norm": [round(float(np.hypot(*v.force[i])), 6) if ok[i] else None for i in range(n)],
                "q_f": [round(float(q[i]), 6) if ok[i] else None for i in range(n)]}, wall)
        g = self.geo
        for i in range(n):
            if v.uav_ok[i]:
                lat_, lon_ = g.to_latlon(v.uav[i, S_X], v.uav[i, S_Y])
                log.fix(f"/vehicle/{i + 1}/fix", lat_, lon_, g.alt0 + self.fleet.pos[i, 2], wall)
        for j in range(v.T):
            if v.tgt_ok[j]:
                lat_, lon_ = g.to_latlon(v.tgt[j, S_X], v.tgt[j, S_Y])
                log.fix(f"/target/{j}/fix", lat_, lon_, g.alt0, wall)
        log.scene(self.scene(), wall)
        log.maybe_flush()

    def scene(self) -> list[dict]:
        v, s, alt = self.view, self.geo.mpu, self.m.world.altitude
        q = {"x": 0, "y": 0, "z": 0, "w": 1}

        def pose(x, y, z=0.0):
            return {"position": {"x": x * s, "y": y * s, "z": z}, "orientation": q}
        ents = [{"id": "obstacles", "cylinders": [
            {"pose": pose(x, y, alt / 2), "size": {"x": 2 * r * s, "y": 2 * r * s, "z": alt},
             "bottom_scale": 1, "top_scale": 1, "color": {"r": 0.5, "g": 0.5, "b": 0.5, "a": 0.6}}
            for x, y, r in self.obstacles]}]
        d = 2 * self.m.uav.radius * s
        ents.append({"id": "uavs", "spheres": [
            {"pose": pose(v.uav[i, S_X], v.uav[i, S_Y], alt), "size": {"x": d, "y": d, "z": d},
             "color": {"r": 0.1, "g": 0.4, "b": 1.0, "a": 1.0}} for i in range(v.N) if v.uav_ok[i]]})
        ro = self.m.task.ring.outer * 2 * s
        ents.append({"id": "targets", "spheres": [
            {"pose": pose(v.tgt[j, S_X], v.tgt[j, S_Y]), "size": {"x": d, "y": d, "z": d},
             "color": {"r": 1.0, "g": 0.2, "b": 0.1, "a": 1.0}} for j in range(v.T) if v.tgt_ok[j]],
            "cylinders": [{"pose": pose(v.tgt[j, S_X], v.tgt[j, S_Y], alt), "size": {"x": ro, "y": ro, "z": 1.0},
                           "bottom_scale": 1, "top_scale": 1, "color": {"r": 0.2, "g": 0.8, "b": 0.2, "a": 0.2}}
                          for j in range(v.T) if v.tgt_ok[j]]})
        return ents
