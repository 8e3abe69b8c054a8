"""The ``sos-sim`` command line."""

from __future__ import annotations

import argparse
import sys

from . import __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sos-sim",
        description="Sum-of-squares certificates of (Te, gamma, delta)-similarity between control systems.",
        epilog="Example: python examples/sos_basics.py  (the SOS engine on textbook problems)",
    )
    parser.add_argument("--version", action="version", version=f"sos-sim {__version__}")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    parser.parse_args(argv)
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
