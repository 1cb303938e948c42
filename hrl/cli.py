"""The `hrl` command line: one subcommand per job; each module under hrl/commands/ adds its own."""

from __future__ import annotations

import argparse
import sys
from typing import Callable, Optional, Sequence

from hrl.commands import bench, demo, eval_option, record_starts, reproduce, run, train_manager, train_option
from hrl.commands import inspect as inspect_cmd  # keeps the stdlib name free

#: (module) each with `NAME`, `HELP`, `add_arguments(parser)` and `main(args) -> int`.
_COMMANDS = (demo, run, train_option, eval_option, train_manager, record_starts, reproduce, bench, inspect_cmd)


from hrl.errors import UserError  # noqa: F401  (commands import it from here)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hrl",
        description=(
            "Hierarchical RL for pick-and-place on a Franka Panda (robosuite PickPlace, MuJoCo): "
            "reach/grasp/place options, a manager that sequences them, and MCAP episode logs."
        ),
    )
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="show robosuite's start-up messages (also: HRL_VERBOSE=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _COMMANDS:
        doc = mod.__doc__ or ""
        if "{recipes}" in doc:
            from hrl.recipes import help_text

            doc = doc.replace("{recipes}", help_text())
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=doc,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.add_arguments(p)
        p.set_defaults(_main=mod.main)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verbose:
        from envs.startup import set_verbose

        set_verbose()
    fn: Optional[Callable[[argparse.Namespace], int]] = getattr(args, "_main", None)
    if fn is None:
        parser.print_help()
        return 2
    _sigterm_interrupts()
    try:
        return int(fn(args) or 0)
    except (UserError, FileNotFoundError) as exc:  # the user's to fix; anything else is a bug: traceback
        print(f"hrl {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hrl {args.command}: interrupted", file=sys.stderr)
        return 130


def _sigterm_interrupts() -> None:
    """SIGTERM (kill, a scheduler's stop) ends a command as Ctrl-C does: files finished, locks released."""
    import signal
    import threading

    def handler(signum, frame):  # noqa: ARG001
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, handler)


if __name__ == "__main__":
    sys.exit(main())
