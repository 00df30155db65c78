"""The ``demcal`` command line."""

from __future__ import annotations

import argparse
import sys
import time

from demcal import __version__

__all__ = ["main"]


def _verify(args: argparse.Namespace) -> int:
    from demcal.verify import BENCHMARKS, format_table, run_all

    names = args.only or list(BENCHMARKS)
    t0 = time.perf_counter()
    checks = run_all(names)
    print(format_table(checks))
    failed = [c for c in checks if not c.ok]
    print(f"\n{len(checks) - len(failed)} of {len(checks)} checks within tolerance ({time.perf_counter() - t0:.1f} s)")
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="demcal", description="Fast, verified DEM for calibrating bulk materials.")
    parser.add_argument("--version", action="version", version=f"demcal {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("verify", help="run the single-contact verification benchmarks (Chung & Ooi 2011) and print the table")
    p.add_argument("--only", nargs="+", metavar="NAME", help="benchmarks to run (default: all)")
    p.set_defaults(func=_verify)
    args = parser.parse_args(argv)
    if getattr(args, "only", None):
        from demcal.verify import BENCHMARKS

        unknown = [n for n in args.only if n not in BENCHMARKS]
        if unknown:
            parser.error(f"--only: unknown benchmark(s) {', '.join(unknown)}; valid: {', '.join(BENCHMARKS)}")
    result: int = args.func(args)
    return result


if __name__ == "__main__":
    sys.exit(main())
