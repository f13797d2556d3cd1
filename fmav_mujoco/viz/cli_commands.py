"""The recording commands of the ``fmav`` CLI: ``fmav record SCENARIO|TASK`` and ``fmav plot section-wake``.

Registered by :func:`add_recording_commands` from :mod:`fmav_mujoco.cli`; rerun and matplotlib are
imported only when a command runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_recording_commands", "add_decimation_arguments", "recorder_options"]


def _print(msg: str) -> None:
    print(msg, flush=True)


def add_decimation_arguments(p: argparse.ArgumentParser) -> None:
    """The recorder's decimation options (defaults: ~50 state samples and ~10 wake frames per wingbeat)."""
    p.add_argument("--every", type=int, default=None, help="record the state every k-th physics step")
    p.add_argument("--wake-every", type=int, default=None,
                   help="record the wake every k-th physics step (0: no wake)")
    p.add_argument("--wake-stride", type=int, default=1, help="keep every k-th vortex of each wing (default 1)")
    p.add_argument("--max-wake-points", type=int, default=None, help="at most this many vortices per wing and frame")
    p.add_argument("--section", default=None, metavar="SIDE:STRIP",
                   help="the strip of the 2-D section view, e.g. left:11 (default: left wing, strip nearest 0.7 R)")


def recorder_options(args: argparse.Namespace) -> dict:
    """FlightRecorder keyword arguments from :func:`add_decimation_arguments`' options."""
    out = {"every": args.every, "wake_every": args.wake_every, "wake_stride": args.wake_stride,
           "max_wake_points": args.max_wake_points}
    if args.section:
        side, _, strip = args.section.partition(":")
        try:
            out["section"] = (side, int(strip))
        except ValueError:
            raise ValueError(f"--section {args.section!r}: expected SIDE:STRIP, e.g. left:11") from None
    return out


def cmd_record(args: argparse.Namespace) -> int:
    from .scenarios import record_scenario

    record_scenario(args.name, args.out, aero=args.aero, wingbeats=args.wingbeats, vehicle=args.vehicle,
                    progress=_print, controller=args.controller, seed=args.seed, **recorder_options(args))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    if args.what == "section-wake":
        from .section_movie import write_section_wake

        write_section_wake(args.out_dir, vehicle=args.vehicle, side=args.side, strip=args.strip, warmup=args.warmup,
                           frames=args.frames, png=not args.no_png, gif=not args.no_gif, record=args.record,
                           progress=_print)
        return 0
    raise ValueError(f"unknown plot {args.what!r}; available: section-wake")


def add_recording_commands(sub) -> None:
    """Add ``record`` and ``plot`` to the CLI's subparsers."""
    r = sub.add_parser("record", help="fly a scenario (flap, hover) or a dm-control task and write a rerun recording")
    r.add_argument("name", help="scenario (flap: clamped flapping; hover: closed-loop hover) or task name "
                                "(e.g. hover_still_ci or fmav/hover_still)")
    r.add_argument("--out", default="flight.rrd", help="the .rrd file (default flight.rrd)")
    r.add_argument("--aero", default=None, choices=["quasi_steady", "vortex"],
                   help="aerodynamic tier (default: vortex for flap, quasi_steady for hover and tasks)")
    r.add_argument("--wingbeats", type=float, default=None,
                   help="flight length (default 3 for flap, 10 for hover, the episode for tasks)")
    r.add_argument("--vehicle", default="fmav", help="preset name or MJCF path (default fmav)")
    r.add_argument("--controller", default="baseline", choices=["baseline", "random", "zero"],
                   help="tasks only: the policy (default baseline; zero = the trim wingbeat)")
    r.add_argument("--seed", type=int, default=0, help="tasks only: episode seed (default 0)")
    add_decimation_arguments(r)
    r.set_defaults(func=cmd_record)
    p = sub.add_parser("plot", help="figures for papers: section-wake (one strip's vortices over a wingbeat)")
    p.add_argument("what", choices=["section-wake"])
    p.add_argument("--out-dir", default=".", help="folder for section_wake_NNN.png and section_wake.gif")
    p.add_argument("--vehicle", default="fmav")
    p.add_argument("--side", default="left", help="wing side (default left)")
    p.add_argument("--strip", type=int, default=None, help="strip index (default: nearest 0.7 R)")
    p.add_argument("--warmup", type=float, default=1.0, help="wingbeats flown before the drawn one (default 1)")
    p.add_argument("--frames", type=int, default=24, help="frames over the wingbeat (default 24)")
    p.add_argument("--no-png", action="store_true", help="skip the PNG sequence")
    p.add_argument("--no-gif", action="store_true", help="skip the GIF")
    p.add_argument("--record", default=None, metavar="PATH", help="also write a rerun recording of the flight")
    p.set_defaults(func=cmd_plot)


def check_record_path(path: str | None) -> Path | None:
    """The --record path checked for writability (None stays None)."""
    if path is None:
        return None
    from .rerun_log import check_writable

    return check_writable(path)
