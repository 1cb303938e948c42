"""Inspect an episode MCAP: topics and message counts, duration, metadata and the option timeline.

A file cut off by a crash (or a `.part` file left by one) is read as far as it goes and reported
as truncated. Exit status: 0 for a complete file, 1 for a truncated one, 2 for a missing file or
one that is not MCAP.
"""

from __future__ import annotations

import argparse
import sys

NAME = "inspect"
HELP = "print an episode MCAP's topics, duration, metadata and option timeline (exit 1 if truncated)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.mcap", help="an episode log written by EpisodeLogger (a .part file works too)")


def main(args: argparse.Namespace) -> int:
    from hrl.mcaplog.reader import NotMcapError, format_report, read_report

    try:
        rep = read_report(args.file)
    except FileNotFoundError:
        print(f"hrl inspect: error: {args.file}: no such file", file=sys.stderr)
        return 2
    except IsADirectoryError:
        print(f"hrl inspect: error: {args.file} is a folder; pass one of its .mcap files", file=sys.stderr)
        return 2
    except NotMcapError as exc:
        print(f"hrl inspect: error: {args.file} is not an MCAP file: {exc}", file=sys.stderr)
        return 2
    print(format_report(rep))
    return 0 if rep.complete else 1
