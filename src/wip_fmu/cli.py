"""The ``wip-fmu`` command line: one function per subcommand; user errors become one line and exit 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def cmd_build(args: argparse.Namespace) -> int:
    from .build import build_fmus

    for path in build_fmus(Path(args.output)):
        print(path)
    return 0


def parser() -> argparse.ArgumentParser:
    main = argparse.ArgumentParser(prog="wip-fmu", description=__doc__)
    sub = main.add_subparsers(dest="command", required=True)
    build = sub.add_parser("build", help="build WipPlant.fmu, WipObserver.fmu and WipController.fmu")
    build.add_argument("-o", "--output", default="fmus", help="folder for the FMUs (default: fmus)")
    build.set_defaults(func=cmd_build)
    return main


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (OSError, ValueError) as error:
        print(f"wip-fmu {args.command}: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
