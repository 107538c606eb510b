"""``mdslip`` command line: one subcommand per task (see ``mdslip --help``)."""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from mdslip_core.cli import commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mdslip", description="MD-SLIP hopper analysis and paper reproduction.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="<command>")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands.__name__}.{info.name}").add_commands(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:  # bad argument values reach the user as one clear line
        print(f"mdslip {args.command}: error: {exc}", file=sys.stderr)
        return 2
