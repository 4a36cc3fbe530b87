"""Draw a flight from its MCAP log alone: tracks, targets, obstacles, final formation."""

from __future__ import annotations

import math

from uavbridge.bridge.mcaplog import read
from uavbridge.errors import UserError


def load_flight(path: str) -> dict:
    meta, steps, report = None, [], None
    try:
        for topic, _, d in read(path, {"/bridge/meta", "/bridge/step", "/bridge/report"}):
            if topic == "/bridge/meta":
                meta = d
            elif topic == "/bridge/step":
                steps.append(d)
            else:
                report = d
    except FileNotFoundError:
        raise UserError(f"{path}: no such flight log") from None
    except OSError as e:
        raise UserError(f"{path}: cannot read: {e.strerror}") from None
    if meta is None:
        raise UserError(f"{path}: not a uavbridge flight log (no /bridge/meta)")
    return {"meta": meta, "steps": steps, "report": report}


def scene(fl: dict, upto: int):
    """The first ``upto`` decisions of a flight as a :class:`~uavbridge.sim.draw.Scene`."""
    import numpy as np

    from uavbridge.sim.draw import Scene, Track
    meta, steps = fl["meta"], fl["steps"][:upto]

    def track(key: str, i: int) -> Track:
        rows = [(s[key][i][:2], s.get("t_vehicle", s.get("k", 0) * meta["dt"])) for s in steps
                if s[f"{key}_ok"][i]]
        return Track(np.array([r[0] for r in rows], float).reshape(-1, 2),
                     np.array([r[1] for r in rows], float))
    return Scene(bounds=tuple(meta["bounds"]), metres_per_unit=meta.get("metres_per_unit", 1.0),
                 uavs=[track("uav", i) for i in range(meta["vehicles"])],
                 targets=[track("tgt", j) for j in range(meta["targets"])],
                 obstacles=[tuple(o) for o in meta["obstacles"]], ring=tuple(meta["ring"]),
                 uav_radius=meta["uav_radius"])


def _draw(ax, fl: dict, upto: int) -> None:
    from uavbridge.sim.draw import draw_scene
    meta, steps = fl["meta"], fl["steps"][:upto]
    ax.clear()
    draw_scene(ax, scene(fl, upto))
    rep = fl.get("report") or {}
    last = steps[-1] if steps else {}
    ax.set_title(f"{meta['mission']} · {meta['policy']} · {meta.get('profile')} · step {last.get('k', 0)}"
                 + (f" · {rep.get('outcome')}" if rep and upto >= len(fl['steps']) else ""), fontsize=9)


def render(path: str, png: str | None = None, gif: str | None = None, frames: int = 60) -> dict:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fl = load_flight(path)
    fig, ax = plt.subplots(figsize=(7.6, 6), dpi=100)
    fig.subplots_adjust(left=0.1, right=0.76)  # the legend sits right of the map
    try:
        if png:
            _draw(ax, fl, len(fl["steps"]))
            try:
                fig.savefig(png, bbox_inches="tight")
            except OSError as e:
                raise UserError(f"{png}: cannot write: {e.strerror}") from None
        if gif:
            from matplotlib.animation import FuncAnimation, PillowWriter
            nsteps = max(len(fl["steps"]), 1)
            idx = sorted({max(1, math.ceil(nsteps * (q + 1) / frames)) for q in range(frames)})
            anim = FuncAnimation(fig, lambda u: _draw(ax, fl, u), frames=idx)
            try:
                anim.save(gif, writer=PillowWriter(fps=10))
            except OSError as e:
                raise UserError(f"{gif}: cannot write: {e.strerror}") from None
    finally:
        plt.close(fig)
    return fl
