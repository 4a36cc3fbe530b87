"""The client side of the SITL's own two commands (docs/sitl.md): the scenario reset
(MAV_CMD_USER_1) and lockstep (MAV_CMD_USER_2). A real autopilot answers neither."""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.commander import Commander, FlightError, result_name

SCENARIO_RESET = mav.MAV_CMD_USER_1
LOCKSTEP = mav.MAV_CMD_USER_2


def reset_scenario(cmd: Commander, scenario: tuple[int, int, int]) -> bool:
    """Re-draw the world as episode i of the ``eval`` set and re-spawn the vehicles (one
    command to vehicle 1; the world is shared); → the SITL flies the env twin (its ACK's
    result_param2 is 1), not the realistic vehicle."""
    i, of, seed = scenario
    what = (f"the scenario reset for episode {i} (MAV_CMD_USER_1, a `uavbridge sitl` command; "
            f"a real autopilot flies one episode per fly run, without --seed)")
    try:
        r = cmd.command_ack(0, SCENARIO_RESET, i, of, seed, 0, 0, 0, 0, timeout=3.0)
    except FlightError:
        raise FlightError(f"vehicle 1 did not answer {what}") from None
    if r != mav.MAV_RESULT_ACCEPTED:
        raise FlightError(f"vehicle 1 answered {result_name(r)} to {what}")
    return cmd.fleet.ack_param2.get((0, SCENARIO_RESET), 0) == 1


class Lockstep:
    """Stop the SITL's clock at each decision: it runs one decision period per grant and
    holds, so each decision sees the world at exactly its instant, and its setpoints act
    from that instant on, as the env applies an action — at any --speedup and load."""

    def __init__(self, cmd: Commander) -> None:
        self.cmd = cmd
        self.active = False
        self.t_hold: float | None = None

    def start(self) -> bool:
        """Hold now (param1 0) and wait for the snapshot — every vehicle and target at the
        hold time, the first decision's instant; False if the SITL refuses."""
        cmd = self.cmd
        r = cmd.command_ack(0, LOCKSTEP, 0, 0, 0, 0, 0, 0, 0, timeout=3.0)
        if r != mav.MAV_RESULT_ACCEPTED:
            return False
        self.t_hold = cmd.fleet.ack_param2.get((0, LOCKSTEP), 0) * 1e-3
        self.active = True
        cmd.wait(lambda: self.snapshot_in(self.t_hold), 5.0, "the SITL's lockstep snapshot")
        return True

    def snapshot_in(self, t: float) -> bool:
        """Every vehicle not lost and every target heard has a sample of time ≥ t."""
        f = self.cmd.fleet
        live = ~f.lost
        heard = np.isfinite(f.tgt_t)
        return bool((f.pos_t[live] >= t - 1e-6).all() and (f.tgt_t[heard] >= t - 1e-6).all())

    def grant(self, t: float) -> None:
        """Let the SITL run until vehicle time ``t`` (no ACK awaited)."""
        self.cmd.link.command(0, LOCKSTEP, int(round(t * 1000)), 0, 0, 0, 0, 0, 0)

    def stop(self, notes: list[str]) -> None:
        if not self.active:
            return
        self.active = False
        try:
            self.cmd.command_ack(0, LOCKSTEP, -1, 0, 0, 0, 0, 0, 0, timeout=2.0)
        except FlightError as e:
            notes.append(str(e))
