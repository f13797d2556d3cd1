"""Run every benchmark and print its table: ``python -m benchmarks [--quick]``."""

import argparse

from . import bench_hover


def main() -> None:
    p = argparse.ArgumentParser(prog="python -m benchmarks")
    p.add_argument("--quick", action="store_true", help="fewer wingbeats and repeats (a smoke run)")
    args = p.parse_args()
    bench_hover.run(quick=args.quick)


if __name__ == "__main__":
    main()
