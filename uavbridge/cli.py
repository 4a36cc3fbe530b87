"""``uavbridge`` command line: one subcommand per module in ``uavbridge/commands``.

Expected failures (:class:`~uavbridge.errors.UserError`) print one line to stderr and exit
with code 2, no traceback; Ctrl-C exits 130; a closed output pipe exits 141 silently.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# Each module exposes ``add_parser(subparsers)`` and ``run(args) -> int``.

COMMANDS = ["sim", "train", "eval", "sitl", "fly", "replay", "demo", "compare"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uavbridge", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        mod = importlib.import_module(f"uavbridge.commands.{name}")
        sp = mod.add_parser(sub)
        sp.set_defaults(_run=mod.run)
    return p


def main(argv: list[str] | None = None) -> int:
    from uavbridge.errors import UserError

    args = build_parser().parse_args(argv)
    try:
        rc = int(args._run(args) or 0)
        sys.stdout.flush()  # inside the try: a closed pipe surfaces here, not at exit
        return rc
    except UserError as e:
        print(f"uavbridge {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"uavbridge {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`uavbridge eval … | head`): quiet, like any Unix filter.
        # Point stdout at devnull so the interpreter's final flush does not raise again.
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
