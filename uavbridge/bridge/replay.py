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


def _draw(ax, fl: dict, upto: int) -> None:
    import matplotlib.patches as mp
    meta, steps = fl["meta"], fl["steps"][:upto]
    x0, x1, y0, y1 = meta["bounds"]
    ax.clear()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.add_patch(mp.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.0, ec="k"))
    for x, y, r in meta["obstacles"]:
        ax.add_patch(mp.Circle((x, y), r, color="0.55", alpha=0.7))
    n, T = meta["vehicles"], meta["targets"]
    cm = __import__("matplotlib").colormaps["tab10"]
    for i in range(n):
        pts = [s["uav"][i][:2] for s in steps if s["uav_ok"][i]]
        if pts:
            xs, ys = zip(*pts)
            ax.plot(xs, ys, "-", lw=1.0, color=cm(i % 10))
            ax.plot(xs[-1], ys[-1], "o", ms=5, color=cm(i % 10))
            ax.add_patch(mp.Circle((xs[-1], ys[-1]), meta["uav_radius"], fill=False, color=cm(i % 10)))
    rin, rout = meta["ring"]
    for j in range(T):
        pts = [s["tgt"][j][:2] for s in steps if s["tgt_ok"][j]]
        if pts:
            xs, ys = zip(*pts)
            ax.plot(xs, ys, "--", lw=0.8, color="r")
            ax.plot(xs[-1], ys[-1], "r*", ms=10)
            for rr in (rin, rout):
                ax.add_patch(mp.Circle((xs[-1], ys[-1]), rr, fill=False, ls=":", color="g"))
    rep = fl.get("report") or {}
    last = steps[-1] if steps else {}
    ax.set_title(f"{meta['mission']} · {meta['policy']} · {meta.get('profile')} · step {last.get('k', 0)}"
                 + (f" · {rep.get('outcome')}" if rep and upto >= len(fl['steps']) else ""), fontsize=9)


def render(path: str, png: str | None = None, gif: str | None = None, frames: int = 60) -> dict:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fl = load_flight(path)
    fig, ax = plt.subplots(figsize=(6, 6), dpi=100)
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
