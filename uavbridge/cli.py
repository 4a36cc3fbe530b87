"""``uavbridge`` command line: one subcommand per module in ``uavbridge/commands``.

Expected failures (:class:`~uavbridge.errors.UserError`) print one line to stderr and exit
with code 2, no traceback; Ctrl-C exits 130; a closed output pipe exits 141 silently.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# Each module exposes ``add_parser(subparsers)`` and ``run(args) -> int``.

COMMANDS = ["sim", "train", "eval", "sitl", "fly", "replay", "demo", "compare", "export",
            "analyze"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uavbridge", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"uavbridge.commands.{name}")
            sp = mod.add_parser(sub)
            sp.set_defaults(_run=mod.run)
        except ModuleNotFoundError as e:  # a torch-free install (docs/bridge.md) flies .onnx
            if not e.name or e.name.split(".")[0] == "uavbridge":
                raise
            _unavailable(sub, name, e.name)
    return p


def _unavailable(sub: argparse._SubParsersAction, name: str, missing: str) -> None:
    from uavbridge.errors import UserError

    def run(args: argparse.Namespace) -> int:
        raise UserError(f"needs the '{missing}' package, which is not installed")
    # no option prefix: every argument lands in ``rest``, so the user sees what is missing
    sp = sub.add_parser(name, help=f"(needs {missing})", add_help=False, prefix_chars="\x00")
    sp.add_argument("rest", nargs="*")
    sp.set_defaults(_run=run)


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
    except ModuleNotFoundError as e:
        # a package this command needs is not installed (a torch-free flight install has
        # no torch): an install matter, not a bug — one line, as for bad input
        if not e.name or e.name.split(".")[0] == "uavbridge":
            raise
        print(f"uavbridge {args.command}: error: needs the '{e.name}' package, which is not "
              f"installed", file=sys.stderr)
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
