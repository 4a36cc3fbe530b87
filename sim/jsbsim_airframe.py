"""A fleet of JSBSim 6-DOF airframes flying guidance demands: the SITL's ``--model jsbsim``.

One ``jsbsim.FGFDMExec`` per vehicle, stepped at the physics rate (``dt``, default 1/120 s)
with the inner loops of ``inner_loops.py`` closing roll, pitch / TECS-like and throttle on
each step. :meth:`JsbsimFleet.step` takes the guidance demands of all vehicles (bank rad,
+ right wing down; airspeed m/s; altitude m above the origin) and the wind each one feels
(NED, m/s, the air's velocity), and returns the state arrays in the project's conventions:
``x``/``y`` metres east/north of the origin, ``alt`` metres above it, ``psi`` the heading
(rad, 0 = east, counter-clockwise, as in ``sim/vehicle.py``), ``vt`` the airspeed, ``vn``/
``ve``/``vd`` the ground velocity (NED, m/s), ``phi``/``theta`` roll and pitch (rad).

Wind and gusts enter through JSBSim's atmosphere (``atmosphere/wind-*-fps``); turbulence is
injected as part of that wind (the caller adds its Dryden gusts, ``sim/wind.py``), so the
kinematic and the 6-DOF models feel the same seeded gust realization; JSBSim's own
turbulence model stays off.

A vehicle whose state turns non-finite, or that touches the ground after it has flown, is
flagged in ``crashed`` and no longer stepped; the others fly on.

``jsbsim`` is imported lazily: a missing package or an airframe that fails to load raises a
one-line :class:`~uavbridge.errors.UserError` naming the file.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from uavbridge.errors import UserError
from uavbridge.sim.inner_loops import InnerLoops, LoopGains
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_W, S_X, S_Y, STATE_DIM

FT = 0.3048
AIRCRAFT_DIR = Path(__file__).resolve().parent / "aircraft"
DEFAULT_AIRFRAME = "aerosonde"
DEFAULT_DT = 1.0 / 120.0
_AIRBORNE_AGL = 3.0     # m: above this a ground-started vehicle counts as flown
_CRASH_AGL = 0.3        # m: a flown vehicle this low has hit the ground
_ROTATE_FRAC = 0.9      # takeoff: rotate at this fraction of the demanded airspeed
_TAKEOFF_PITCH = 0.17   # rad: climb-out pitch until airborne
_CLIMB_THROTTLE = 0.6   # throttle the loops start from after a takeoff
_SPIN_UP_S = 1.0        # s of propeller spin-up before an airborne start
# Starting values of the inner loops' integrators (angle of attack, elevator, throttle of
# level flight near 20 m/s); they settle to the true trim within a few seconds.
_ALPHA_GUESS = 0.15
_ELEVATOR_GUESS = -0.45
_THROTTLE_GUESS = 0.16

# Read every step, in this order (one pre-fetched property node per name and vehicle).
_READ = ("attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
         "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
         "velocities/vt-fps", "position/h-sl-ft", "velocities/h-dot-fps", "aero/alpha-rad",
         "position/lat-geod-deg", "position/long-gc-deg",
         "velocities/v-north-fps", "velocities/v-east-fps", "velocities/v-down-fps",
         "position/h-agl-ft")
_COLS = ("phi", "theta", "yaw", "p", "q", "r", "vt", "h_sl", "hdot", "alpha",
         "lat", "lon", "vn", "ve", "vd", "agl")
_SCALE = {"vt": FT, "h_sl": FT, "hdot": FT, "vn": FT, "ve": FT, "vd": FT, "agl": FT}
_LIBC = ctypes.CDLL(None)
_CONTROLS = ("fcs/aileron-cmd-norm", "fcs/elevator-cmd-norm", "fcs/rudder-cmd-norm",
             "fcs/throttle-cmd-norm")
_WIND = ("atmosphere/wind-north-fps", "atmosphere/wind-east-fps", "atmosphere/wind-down-fps")


class TangentPlane(Protocol):
    """The mission's flat-earth plane (``uavbridge.mavlink.geo.Geo``: sim/ may not import
    the MAVLink layer, so the caller hands it in): env units ↔ lat/lon about an origin."""

    lat0: float
    lon0: float
    alt0: float  # m AMSL of the origin (the ground)
    mpu: float   # metres per env unit

    def to_latlon(self, x, y): ...

    def from_latlon(self, lat, lon): ...


@dataclass(frozen=True)
class Pose:
    """An initial condition: metres east/north of the origin, altitude above it, heading
    (rad, 0 = east, CCW), airspeed m/s; ``on_ground`` starts at rest on the runway."""

    x: float = 0.0
    y: float = 0.0
    alt: float = 60.0
    psi: float = 0.5 * math.pi
    airspeed: float = 20.0
    on_ground: bool = False


def _import_jsbsim():
    try:
        import jsbsim
    except ImportError:
        raise UserError("--model jsbsim needs the jsbsim package: pip install 'uavbridge[jsbsim]'"
                        ) from None
    return jsbsim


def airframe_file(airframe: str | os.PathLike) -> Path:
    """A bundled airframe's name (``aerosonde``) or a path to a JSBSim aircraft XML."""
    p = Path(airframe)
    if p.suffix == ".xml":
        return p.resolve()
    return AIRCRAFT_DIR / str(airframe) / f"{airframe}.xml"


@contextlib.contextmanager
def _captured_stdout():
    """JSBSim prints its banner, load report and parse errors on fd 1, past Python's
    sys.stdout: capture them; the yielded list receives the text."""
    text: list[str] = []
    saved = os.dup(1)
    try:
        with tempfile.TemporaryFile(mode="w+") as tmp:
            os.dup2(tmp.fileno(), 1)
            try:
                yield text
            finally:
                _LIBC.fflush(None)  # C++ iostreams write through C stdio's buffer
                os.dup2(saved, 1)
                tmp.seek(0)
                text.append(tmp.read())
    finally:
        os.close(saved)


def _last_error(text: str) -> str:
    """The load report's last non-blank line, ANSI colours stripped, for a one-line error."""
    lines = [re.sub(r"\x1b\[[0-9;]*m", "", ln).strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    return lines[-1] if lines else "no reason given"


class JsbsimFleet:
    """``n`` JSBSim vehicles at physics step ``dt`` in the plane ``geo`` (its origin is the
    ground; positions here are metres whatever the plane's units)."""

    def __init__(self, n: int, airframe: str | os.PathLike = DEFAULT_AIRFRAME,
                 dt: float = DEFAULT_DT, *, geo: TangentPlane,
                 gains: LoopGains | None = None) -> None:
        if not 1.0 / 200.0 <= dt <= 1.0 / 50.0:
            raise UserError(f"jsbsim physics step {dt} s: must be 1/200 .. 1/50 s")
        self.n, self.dt = n, dt
        self.file = airframe_file(airframe)
        self.geo = geo
        self.loops = InnerLoops(n, gains)
        self._jsbsim = _import_jsbsim()
        self._fdm: list = [None] * n
        self._rd: list = [None] * n          # per vehicle: getters of _READ
        self._wr: list = [None] * n          # setters of _CONTROLS
        self._wind_nodes: list = [None] * n  # setters of _WIND
        for i in range(n):
            self._load(i)
        self.raw = np.zeros((n, len(_READ)))  # as read, JSBSim's units
        self.si = np.zeros((n, len(_READ) + 1))  # SI, plus the altitude above the origin
        self._scale = np.array([_SCALE.get(c, 1.0) for c in _COLS])
        self.cols = {c: self.si[:, k] for k, c in enumerate(_COLS + ("alt",))}
        self.controls = np.zeros((n, len(_CONTROLS)))
        self.wind = np.full((n, 3), np.nan)
        self.crashed = np.zeros(n, bool)
        self.flown = np.zeros(n, bool)
        self.takeoff = np.zeros(n, bool)
        self.time = 0.0

    def _load(self, i: int) -> None:
        """A fresh FDM for vehicle ``i``, with its property nodes pre-fetched."""
        jsbsim, f = self._jsbsim, self.file
        if not f.is_file():
            raise UserError(f"{f}: no such JSBSim airframe")
        err = None
        with _captured_stdout() as out:
            fdm = jsbsim.FGFDMExec(root_dir=jsbsim.get_default_root_dir())
            fdm.set_debug_level(0)
            fdm.set_aircraft_path(str(f.parent.parent))
            try:
                ok = fdm.load_model(f.stem)
            except Exception as e:  # jsbsim raises BaseError subclasses with the parser's text
                ok, err = False, " ".join(str(e).split())
        if not ok:
            raise UserError(f"{f}: JSBSim could not load it: {err or _last_error(out[0])}")
        fdm.set_dt(self.dt)
        pm = fdm.get_property_manager()

        def node(name):
            nd = pm.get_node(name, False)
            if nd is None:
                raise UserError(f"{f}: the airframe has no property {name}")
            return nd

        self._fdm[i] = fdm
        self._rd[i] = [node(p).get_double_value for p in _READ]
        self._wr[i] = [node(p).set_double_value for p in _CONTROLS]
        self._wind_nodes[i] = [node(p).set_double_value for p in _WIND]

    # -- initial conditions ------------------------------------------------------------
    def reset(self, i: int, pose: Pose) -> None:
        """Place vehicle ``i`` at ``pose``: airborne, wings level at its airspeed with the
        propeller turning (the inner loops trim it within seconds), or at rest on the
        ground for a takeoff. A crashed vehicle gets a fresh FDM (a diverged one keeps NaNs
        in its propeller and servo states across run_ic)."""
        if self.crashed[i]:
            self._load(i)
        fdm = self._fdm[i]
        for set_wind in self._wind_nodes[i]:
            set_wind(0.0)
        self.wind[i] = 0.0
        thr = self.loops.g.thr_min if pose.on_ground else _THROTTLE_GUESS
        # JSBSim's propeller torque reaction is power / max(omega, 0.01): a propeller
        # driven from rest kicks the airframe over in one step. JSBSim keeps the RPM across
        # run_ic, so spin it up first, in flight (on the gear the kick diverges), then
        # place the vehicle.
        self._initial_conditions(fdm, Pose(pose.x, pose.y, max(pose.alt, 100.0), pose.psi,
                                           max(pose.airspeed, 20.0)))
        fdm["fcs/throttle-cmd-norm"] = thr
        for _ in range(round(_SPIN_UP_S / self.dt)):
            fdm.run()
        self._initial_conditions(fdm, pose)
        self.loops.reset(i, alpha_trim=_ALPHA_GUESS, elevator_trim=_ELEVATOR_GUESS,
                         throttle_trim=thr)
        self.crashed[i] = False
        self.flown[i] = not pose.on_ground
        self.takeoff[i] = pose.on_ground
        self._read(i)
        if not np.isfinite(self.raw[i]).all():
            self.crashed[i] = True
            self.raw[i] = np.nan_to_num(self.raw[i])

    def _initial_conditions(self, fdm, pose: Pose) -> None:
        lat, lon = self.geo.to_latlon(pose.x / self.geo.mpu, pose.y / self.geo.mpu)
        ground = self.geo.alt0
        fdm["ic/terrain-elevation-ft"] = ground / FT
        fdm["ic/lat-geod-deg"] = lat
        fdm["ic/long-gc-deg"] = lon
        fdm["ic/psi-true-deg"] = math.degrees(0.5 * math.pi - pose.psi) % 360.0
        fdm["ic/phi-deg"] = 0.0
        if pose.on_ground:
            fdm["ic/h-agl-ft"] = 0.3 / FT
            fdm["ic/vt-fps"] = 0.0
            fdm["ic/theta-deg"] = 0.0
        else:
            fdm["ic/h-sl-ft"] = (ground + pose.alt) / FT
            fdm["ic/vt-fps"] = pose.airspeed / FT
            fdm["ic/gamma-deg"] = 0.0
            fdm["ic/alpha-deg"] = math.degrees(_ALPHA_GUESS)
        with _captured_stdout():
            fdm.run_ic()

    # -- stepping -----------------------------------------------------------------------
    def _read(self, i: int) -> None:
        row = self.raw[i]
        for k, get in enumerate(self._rd[i]):
            row[k] = get()

    def _columns(self) -> dict:
        """The last read state in SI units, as named column views of ``self.si``."""
        np.multiply(self.raw, self._scale, out=self.si[:, :-1])
        np.subtract(self.cols["h_sl"], self.geo.alt0, out=self.cols["alt"])
        return self.cols

    def step(self, demands: np.ndarray, wind_ned: np.ndarray | None = None,
             n_steps: int = 1) -> dict:
        """Advance every live vehicle ``n_steps`` physics steps; ``demands[N, 3]`` = bank
        (rad), airspeed (m/s), altitude (m above the origin); ``wind_ned[N, 3]`` or ``[3]``
        m/s (None: calm). Returns :meth:`state`."""
        if wind_ned is not None:
            self._set_wind(np.broadcast_to(np.asarray(wind_ned, float), (self.n, 3)))
        dem = np.array(demands, float)
        for _ in range(n_steps):
            self._one_step(dem)
        return self.state()

    def _set_wind(self, w: np.ndarray) -> None:
        changed = np.flatnonzero(np.any(w != self.wind, axis=1) & ~self.crashed)
        for i in changed:
            nodes = self._wind_nodes[i]
            for k in range(3):
                nodes[k](w[i, k] / FT)
        self.wind[changed] = w[changed]

    def _one_step(self, dem: np.ndarray) -> None:
        live = ~self.crashed
        c = self._columns()
        if self.takeoff.any():
            dem = self._takeoff_demands(dem, c)
        self.loops.step(c, dem, self.dt, self.controls, live)
        if self.takeoff.any():
            self._takeoff_controls(c, dem)
        ctl = self.controls.tolist()
        idx = np.flatnonzero(live).tolist()
        vals = []
        for i in idx:  # the hot loop: pre-fetched property nodes, no string lookups
            for set_ctl, u in zip(self._wr[i], ctl[i]):
                set_ctl(u)
            try:
                if not self._fdm[i].run():
                    self.crashed[i] = True
            except Exception:  # a diverged FDM may raise; it must not stop the fleet
                self.crashed[i] = True
            vals.extend([get() for get in self._rd[i]])
        if idx:
            rows = np.asarray(idx)
            new = np.array(vals).reshape(len(idx), len(_READ))
            ok = np.isfinite(new).all(axis=1)
            self.raw[rows[ok]] = new[ok]  # a diverged vehicle keeps its last finite state
            self.crashed[rows[~ok]] = True
        agl = self.raw[:, _COLS.index("agl")] * FT
        self.flown |= agl > _AIRBORNE_AGL
        done = self.takeoff & self.flown
        for i in np.flatnonzero(done):  # hand the climb-out over to the loops, bumplessly
            self.loops.reset(i, alpha_trim=float(self.cols["alpha"][i]),
                             elevator_trim=float(self.controls[i, 1]),
                             throttle_trim=_CLIMB_THROTTLE)
        self.takeoff &= ~done
        self.crashed |= self.flown & (agl < _CRASH_AGL)
        self.time += self.dt

    def _takeoff_demands(self, dem: np.ndarray, c: dict) -> np.ndarray:
        """A ground-started vehicle: wings level, full climb to its demanded altitude."""
        dem = dem.copy()
        t = self.takeoff
        dem[t, 0] = 0.0
        return dem

    def _takeoff_controls(self, c: dict, dem: np.ndarray) -> None:
        """Ground roll at full throttle with the surfaces neutral (the gear holds the
        wings level; near zero airspeed the loops' gains are meaningless); from the rotate
        speed on, climb out at a fixed pitch with the roll loop engaged."""
        t = self.takeoff
        u = self.controls
        u[t, 3] = 1.0
        u[t, 2] = 0.0
        rotate = t & (c["vt"] > _ROTATE_FRAC * dem[:, 1])
        u[t & ~rotate, :2] = 0.0
        u[rotate, 1] = np.clip(-5.0 * (_TAKEOFF_PITCH - c["theta"][rotate])
                               + 0.5 * c["q"][rotate], -1.0, 1.0)

    # -- state ---------------------------------------------------------------------------
    def state(self) -> dict:
        """Arrays over vehicles (copies): x, y, alt (m), psi (rad, 0 = east, CCW), vt
        (airspeed, m/s), vn, ve, vd (ground velocity, m/s), course (of the ground track,
        rad, as psi), gs (groundspeed, m/s), phi, theta (rad), p, q, r (body rates, rad/s),
        psi_dot (rad/s, CCW positive), crashed (bool)."""
        c = self._columns()
        x, y = self.geo.from_latlon(c["lat"], c["lon"])
        x, y = x * self.geo.mpu, y * self.geo.mpu
        phi, theta = c["phi"], c["theta"]
        # Euler yaw rate from the body rates; the compass turns the other way from psi
        psi_dot = -(c["q"] * np.sin(phi) + c["r"] * np.cos(phi)) / np.maximum(np.cos(theta),
                                                                             1e-3)
        return {"x": x, "y": y, "alt": c["alt"].copy(),
                "psi": np.mod(0.5 * np.pi - c["yaw"] + np.pi, 2.0 * np.pi) - np.pi,
                "vt": c["vt"].copy(), "vn": c["vn"].copy(), "ve": c["ve"].copy(),
                "vd": c["vd"].copy(), "course": np.arctan2(c["vn"], c["ve"]),
                "gs": np.hypot(c["vn"], c["ve"]), "phi": phi.copy(), "theta": theta.copy(),
                "p": c["p"].copy(), "q": c["q"].copy(), "r": c["r"].copy(),
                "psi_dot": psi_dot, "crashed": self.crashed.copy()}

    def vehicle_rows(self, s: dict | None = None) -> np.ndarray:
        """The state as ``sim/vehicle.py`` rows ``[N, STATE_DIM]`` (the plane's env units):
        x, y, alt, psi, airspeed, yaw rate — what the SITL's telemetry reads."""
        s = self.state() if s is None else s
        metres_per_unit = self.geo.mpu
        out = np.empty((self.n, STATE_DIM))
        out[:, S_X] = s["x"] / metres_per_unit
        out[:, S_Y] = s["y"] / metres_per_unit
        out[:, S_ALT] = s["alt"]
        out[:, S_PSI] = s["psi"]
        out[:, S_V] = s["vt"] / metres_per_unit
        out[:, S_W] = s["psi_dot"]
        return out
