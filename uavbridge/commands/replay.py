"""``uavbridge replay``: draw a flight from its MCAP log (tracks, targets, obstacles, formation)."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("replay", help="draw a flight log to PNG/GIF", description=__doc__)
    p.add_argument("log", help="a flight.mcap written by fly or demo")
    p.add_argument("--png", help="draw the whole flight to this PNG")
    p.add_argument("--gif", help="animate the flight to this GIF")
    p.add_argument("--frames", type=int, default=60, help="GIF frames (default 60)")
    return p


def run(args: argparse.Namespace) -> int:
    from uavbridge.bridge.replay import render
    from uavbridge.errors import UserError
    if not args.png and not args.gif:
        raise UserError("give --png and/or --gif")
    if not 1 <= args.frames <= 1000:
        raise UserError(f"--frames must be in 1…1000, got {args.frames}")
    fl = render(args.log, args.png, args.gif, frames=args.frames)
    rep = fl.get("report") or {}
    print(f"{args.log}: {fl['meta']['mission']} · {len(fl['steps'])} steps · outcome "
          f"{rep.get('outcome', 'unknown (log cut short)')}"
          + (f" → {args.png}" if args.png else "") + (f" → {args.gif}" if args.gif else ""))
    return 0
