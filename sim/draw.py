"""The map every PNG draws (``sim --png``, ``eval --png``, ``replay``): the world in metres
east/north of the mission origin, a scale bar, obstacles, target tracks with their rings,
UAV tracks with time marks, and a legend. Matplotlib is imported by the caller's choice of
backend; this module only draws on the axes it is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

OUTCOME_COLOURS = {"success": "tab:green", "collision": "tab:red", "out_of_bounds": "tab:orange",
                   "timeout": "0.35", "interrupted": "0.35"}


@dataclass
class Track:
    """One entity's path: positions [T, 2] (env units) at times [T] (s from the start)."""

    xy: np.ndarray
    t: np.ndarray


@dataclass
class Scene:
    """One episode to draw; lengths in env units (converted to metres here)."""

    bounds: tuple[float, float, float, float]        # x0, x1, y0, y1
    metres_per_unit: float
    uavs: list[Track]
    targets: list[Track]
    obstacles: list[tuple[float, float, float]] = field(default_factory=list)
    ring: tuple[float, float] = (0.0, 0.0)
    uav_radius: float = 0.0
    uav_names: list[str] | None = None               # default "UAV 1" … (MAVLink sysids)


def nice_length(span: float) -> float:
    """A round length near a fifth of ``span`` (1, 2 or 5 × 10^k)."""
    raw = max(span / 5.0, 1e-9)
    k = 10.0 ** math.floor(math.log10(raw))
    return next(m * k for m in (1, 2, 5, 10) if m * k >= raw)


def mark_interval(duration: float) -> float:
    """Seconds between time marks: a round step giving about five along a track."""
    return nice_length(max(duration, 1.0))


def draw_scene(ax, sc: Scene, legend: bool = True, compact: bool = False) -> None:
    import matplotlib.patches as mp
    from matplotlib import colormaps
    from matplotlib.lines import Line2D
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    s = sc.metres_per_unit
    x0, x1, y0, y1 = (b * s for b in sc.bounds)
    ax.set_xlim(x0 - 0.03 * (x1 - x0), x1 + 0.03 * (x1 - x0))
    ax.set_ylim(y0 - 0.03 * (y1 - y0), y1 + 0.03 * (y1 - y0))
    ax.set_aspect("equal")
    ax.add_patch(mp.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.0, ec="k"))
    for x, y, r in sc.obstacles:
        ax.add_patch(mp.Circle((x * s, y * s), r * s, color="0.55", alpha=0.7, lw=0))
    rin, rout = (r * s for r in sc.ring)
    for tr in sc.targets:
        if len(tr.xy):
            p = tr.xy * s
            ax.plot(p[:, 0], p[:, 1], "--", lw=0.9, color="crimson")
            ax.plot(*p[-1], "*", ms=9 if compact else 12, color="crimson", zorder=4)
            for rr in (rin, rout):
                if rr > 0:
                    ax.add_patch(mp.Circle(tuple(p[-1]), rr, fill=False, ls=":", ec="tab:green"))
    duration = max((float(tr.t[-1]) for tr in sc.uavs if len(tr.t)), default=0.0)
    every = mark_interval(duration)
    cm = colormaps["tab10"]
    names = sc.uav_names or [f"UAV {i + 1}" for i in range(len(sc.uavs))]
    for i, tr in enumerate(sc.uavs):
        if not len(tr.xy):
            continue
        c, p = cm(i % 10), tr.xy * s
        ax.plot(p[:, 0], p[:, 1], "-", lw=1.0, color=c)
        ax.plot(*p[0], "o", ms=3, color=c, alpha=0.7)
        ax.plot(*p[-1], "^", ms=4 if compact else 6, color=c, zorder=4)
        if sc.uav_radius > 0 and not compact:
            ax.add_patch(mp.Circle(tuple(p[-1]), sc.uav_radius * s, fill=False, color=c))
        # a time mark where the track first reaches each multiple of `every`
        k = np.searchsorted(tr.t, np.arange(every, tr.t[-1] + 1e-9, every))
        k = k[k < len(p)]
        ax.plot(p[k, 0], p[k, 1], "o", ms=3.5, mfc="white", mec=c, mew=1.0, lw=0, zorder=3)
        if i == 0 and not compact:
            for j, kk in enumerate(k):
                ax.annotate(f"{(j + 1) * every:g} s", p[kk], textcoords="offset points",
                            xytext=(4, 3), fontsize=6, color="0.2")
    bar = nice_length(x1 - x0)
    # beside the map (under the legend) when there is one, so it never hides a track
    where = dict(loc="lower left", bbox_to_anchor=(1.02, 0.0), bbox_transform=ax.transAxes) \
        if legend else dict(loc="lower right")
    ax.add_artist(AnchoredSizeBar(ax.transData, bar, f"{bar:g} m", pad=0.4, sep=3,
                                  frameon=not legend, size_vertical=(y1 - y0) * 0.006,
                                  fontproperties={"size": 6 if compact else 8}, **where))
    if compact:
        ax.set_xticks([])
        ax.set_yticks([])
    else:
        ax.set_xlabel("east of origin (m)")
        ax.set_ylabel("north of origin (m)")
        ax.tick_params(labelsize=7)
    if legend:
        ax.legend(handles=legend_handles(names, every, Line2D, mp, cm), loc="upper left",
                  bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False, borderaxespad=0)


def legend_handles(names: list[str], every: float, Line2D, mp, cm) -> list:
    """Vehicle ids (all of them up to ten, else one entry), targets, obstacles, rings, marks."""
    h = [Line2D([], [], color=cm(i % 10), lw=1.2, marker="^", ms=5, label=n)
         for i, n in enumerate(names[:10])]
    if len(names) > 10:
        h = [Line2D([], [], color=cm(0), lw=1.2, marker="^", ms=5,
                    label=f"UAVs ({len(names)}, colours cycle)")]
    return h + [
        Line2D([], [], color="0.3", marker="o", ms=3, lw=0, label="start"),
        Line2D([], [], color="0.3", marker="o", ms=4, mfc="white", lw=0, label=f"every {every:g} s"),
        Line2D([], [], color="crimson", ls="--", marker="*", ms=9, label="target (track, end)"),
        mp.Patch(color="0.55", alpha=0.7, label="obstacle"),
        Line2D([], [], color="tab:green", ls=":", label="ring (inner, outer)"),
    ]
