"""Run every benchmark and print its table: ``python -m benchmarks [--quick]``."""

import argparse

from . import bench_hover, bench_recording, bench_vortex, bench_vortex_flight
from . import bench_tasks


def main() -> None:
    p = argparse.ArgumentParser(prog="python -m benchmarks")
    p.add_argument("--quick", action="store_true", help="fewer wingbeats and repeats (a smoke run)")
    p.add_argument("only", nargs="?", choices=["hover", "vortex", "vortex-flight", "recording", "tasks"],
                   help="run one benchmark only")
    args = p.parse_args()
    if args.only in (None, "hover"):
        bench_hover.run(quick=args.quick)
    if args.only in (None, "vortex"):
        bench_vortex.run(quick=args.quick)
    if args.only in (None, "vortex-flight"):
        bench_vortex_flight.run(quick=args.quick)
    if args.only in (None, "recording"):
        bench_recording.run(quick=args.quick)
    if args.only in (None, "tasks"):
        bench_tasks.run(quick=args.quick)


if __name__ == "__main__":
    main()
