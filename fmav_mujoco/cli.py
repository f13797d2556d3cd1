"""Command line: ``fmav demo`` (trim and hover the default FMAV), ``fmav trim``, ``fmav validate ...``,
``fmav experiment``, ``fmav run``, ``fmav sweep``, ``fmav fly``."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main"]


def _print(msg: str) -> None:
    print(msg, flush=True)


def _int_list(text: str, option: str) -> tuple[int, ...]:
    """"75,150,300" -> (75, 150, 300); ValueError naming ``option`` for anything else."""
    try:
        return tuple(int(part) for part in text.split(","))
    except ValueError:
        raise ValueError(f"{option} = {text!r}: expected integers separated by commas, e.g. 75,150,300") from None


def _table(rows: list[tuple[str, str]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def cmd_demo(args: argparse.Namespace) -> int:
    from .hover import fly_hover
    from .vehicles import load
    from .viz.rerun_log import check_writable

    out = Path(args.out_dir)
    if not out.is_dir():
        raise ValueError(f"output folder {out} does not exist")
    rrd = None if args.no_record else check_writable(Path(args.record) if args.record else out / "hover.rrd")
    png = check_writable(out / "hover.png")
    vehicle = load(args.vehicle)
    _print(f"fmav demo: {vehicle.name} ({vehicle.path.name}), {args.aero} aerodynamics, {args.duration:g} s of "
           f"closed-loop hover from a {100 * args.offset:g} cm / {args.tilt:g} deg disturbance")
    t0 = time.perf_counter()
    factory = None
    if rrd is not None:
        from functools import partial

        from .viz.recorder import FlightRecorder

        factory = partial(FlightRecorder, path=rrd, every=args.log_every, description="`fmav demo`: closed-loop hover.")
    res = fly_hover(vehicle, duration=args.duration, aero=args.aero, offset_m=args.offset, tilt_deg=args.tilt,
                    log_every=args.log_every, progress=_print, recorder_factory=factory)
    sim, tr = res.sim, res.trim
    rows = [
        ("vehicle mass", f"{1e3 * vehicle.total_mass:.2f} g (weight {1e3 * vehicle.weight:.2f} mN)"),
        ("wing length / span", f"{1e3 * vehicle.planform.length:.0f} mm / {1e3 * _span(sim):.0f} mm"),
        ("wingbeat frequency", f"{sim.kinematics.frequency:g} Hz"),
        ("steps per wingbeat", f"{sim.steps_per_wingbeat} (dt = {1e6 * sim.dt:g} us)"),
        ("strips per wing", f"{sim.strips.n} ({sim.strips.kind})"),
    ]
    rows += [(f"trim {k}", f"{math.degrees(v):.2f} deg") for k, v in tr.parameters.items()]
    rows += [
        ("trim residual (clamped)",
         f"Fz/W - 1 = {tr.lift_to_weight - 1:.1e}, |My|/(W R) = {tr.pitch_moment_ratio:.1e}"),
        ("mean lift / weight (flight)", f"{res.mean_lift_over_weight:.4f}"),
        ("position error RMS / max", f"{100 * res.rms_deviation:.2f} cm / {100 * res.max_deviation:.2f} cm"),
        ("largest tilt", f"{math.degrees(res.max_tilt):.2f} deg"),
        ("wingbeats flown", f"{sim.wingbeat}"),
        ("wall time (flight)", f"{res.wall_time:.2f} s (total {time.perf_counter() - t0:.2f} s with trim)"),
        ("wingbeats per wall-second", f"{res.wingbeats_per_second:.1f}"),
        ("MuJoCo warnings", f"{sim.warnings() or 'none'}"),
    ]
    from .viz.plots import plot_hover

    plot_hover(res.log, png, setpoint_world=res.setpoint_world)
    rows.append(("plot", str(png)))
    if rrd is not None:
        from .viz.scenarios import add_controller_series

        add_controller_series(res.recorder, res.controller)
        res.recorder.close()
        rows.append(("rerun recording", f"{rrd}  (view: rerun {rrd})"))
    _print("\nsummary\n" + _table(rows))
    return 0


def _span(sim) -> float:
    d = sim.data
    ys = [abs(d.xpos[b][1] - d.xpos[sim.root_body_id][1]) for b in sim.wing_body_ids]
    return 2 * (max(ys) + sim.vehicle.planform.length) if len(ys) == 2 else sim.vehicle.planform.length


def cmd_trim(args: argparse.Namespace) -> int:
    from .control.trim import control_derivatives, trim
    from .viz.cli_commands import check_record_path

    record = check_record_path(args.record)
    res = trim(args.vehicle, aero=args.aero, progress=_print if args.verbose else None)
    control_derivatives(res, args.vehicle)
    if record is not None:
        from .viz.scenarios import record_trim

        path = record_trim(res, args.vehicle, record, aero=args.aero)
        _print(f"recorded {path} (two wingbeats at the trim, body clamped)")
    rows = [(k, f"{math.degrees(v):.3f} deg") for k, v in res.parameters.items()]
    rows += [("mean force (N)", str(np.round(res.mean_force, 6))),
             ("mean moment about CoM (N m)", str(np.round(res.mean_moment, 9))),
             ("lift / weight", f"{res.lift_to_weight:.6f}"), ("evaluations", str(res.evaluations))]
    _print(_table(rows))
    _print("control derivatives d(Fz, Mx, My, Mz)/d(thrust, roll, pitch, yaw):\n" + str(res.derivatives))
    return 0


_ENSEMBLE_SUITES = ("hover-wake-ensemble", "hover-step-convergence")
#: the validate options that only some suites read: option -> (the suites, its default where it has one)
_VALIDATE_OPTIONS: dict[str, tuple[tuple[str, ...], object]] = {
    "--quick": (("all",), False),
    "--strict": (("all", *_ENSEMBLE_SUITES), False),
    "--pairs": (("hover-wake-ensemble",), 70),
    "--managed": (("hover-wake-ensemble",), None),
    "--members": (("hover-step-convergence",), 50),
    "--steps": (("hover-step-convergence", "hover-start-convergence"), None),
    "--no-shipped-data": (_ENSEMBLE_SUITES, False),
    "--workers": (_ENSEMBLE_SUITES, 1),
    "--timing": (_ENSEMBLE_SUITES, "advanced"),
    "--cycles": (_ENSEMBLE_SUITES, 20),
}


def _check_validate_options(args: argparse.Namespace, merge: dict[str, object]) -> None:
    """Refuse an option given to a suite that would ignore it (a silently ignored --pairs or --timing
    would leave the user reading another run than the one asked for), then fill in the defaults.

    Raises:
        ValueError: naming the option and the suites it applies to.
    """
    if args.suite != "hover-wake-ensemble" and merge:
        raise ValueError(f"--merge-* options apply to the hover-wake-ensemble suite only, not to {args.suite!r}")
    for option, (suites, default) in _VALIDATE_OPTIONS.items():
        name = option[2:].replace("-", "_")
        given = getattr(args, name)
        if given is not None and given is not False and args.suite not in suites:  # 0 is given, False not
            names = [*suites[:-1], f"and {suites[-1]}"] if len(suites) > 2 else [" and ".join(suites)]
            where = ", ".join(names) + (" suite" if len(suites) == 1 else " suites")
            raise ValueError(f"{option} applies to the {where} only, not to {args.suite!r}")
        if given is None and default is not None:
            setattr(args, name, default)


def cmd_validate(args: argparse.Namespace) -> int:
    merge = {name: value for name, value in (("limit", args.merge_limit), ("hard", args.merge_hard),
                                             ("near", args.merge_near), ("gamma_max", args.merge_gamma_max),
                                             ("hard_rule", args.merge_hard_rule), ("v0", args.merge_v0),
                                             ("core_growth", True if args.merge_core_growth else None))
             if value is not None}
    _check_validate_options(args, merge)
    if args.suite == "all":
        from .validation.report import format_value, write_report

        rep = write_report(args.out_dir, quick=args.quick, progress=_print)
        width = max(len(r.name) for r in rep.results)
        for r in rep.results:
            _print(f"  {'PASS' if r.passed else 'FAIL'}  {r.name:<{width}}  measured {format_value(r.measured)}  "
                   f"reference {format_value(r.reference)}  ({r.criterion}, tol {format_value(r.tolerance)})")
        _print(f"{rep.passed} of {len(rep.results)} checks passed in {rep.wall_time:.0f} s"
               + (f"; FAILED: {', '.join(r.name for r in rep.failed)}" if rep.failed else ""))
        _print(f"wrote {rep.markdown}, {rep.html}, {rep.json} and {len(rep.figures)} figures")
        return 1 if (args.strict and rep.failed) else 0
    if args.suite == "section":
        from .validation.section_plots import write_section_validation

        paths = write_section_validation(args.out_dir, progress=_print)
        _print("wrote " + ", ".join(str(p) for p in paths))
        return 0
    if args.suite == "beam":
        from .validation.beam_plots import write_beam_validation

        _print(f"wrote {write_beam_validation(args.out_dir, progress=_print)}")
        return 0
    if args.suite == "robofly":
        from .validation.robofly_plots import write_robofly_validation

        paths, _ = write_robofly_validation(args.out_dir, progress=_print)
        _print("wrote " + ", ".join(str(p) for p in paths))
        _print(paths[-1].read_text())
        return 0
    if args.suite == "sweep-rotation":
        from .validation.robofly_plots import write_rotation_sweep

        path, res = write_rotation_sweep(args.out_dir, progress=_print)
        for tier in ("quasi_steady", "vortex"):
            pairs = ", ".join(f"{a:+.2f}: {c:.2f}" for a, c in zip(res["advance"], res[tier]["cl"]))
            _print(f"  {tier} mean C_L by advance: {pairs}")
        _print(f"wrote {path}")
        return 0
    if args.suite == "hover-wake-ensemble":
        from .validation.hover_wake_ensemble import DATA_DIR, run_ensemble, to_decide_text

        s, paths = run_ensemble(args.out_dir, timing=args.timing, n_pairs=args.pairs, cycles=args.cycles,
                                workers=args.workers, merge=merge, progress=_print, n_managed=args.managed,
                                data_dirs=() if args.no_shipped_data else (DATA_DIR,))
        a = s.age
        _print(_table([("complete pairs", f"{s.pairs} (diverged: {s.diverged or 'none'})"),
                       ("managed runs alone (not in the change)", str(s.managed_only)),
                       ("mean C_L managed / unmanaged (the pairs)",
                        f"{s.mean_managed:.4f} / {s.mean_unmanaged:.4f}" if s.pairs else "-"),
                       ("lift change of the ensemble mean", f"{100 * s.change:+.2f} % +- {100 * s.standard_error:.2f} %"
                        f" (1 SE; by batch means over neighbouring k +- {100 * s.batch_standard_error:.2f} %)"),
                       ("drag change of the ensemble mean", f"{100 * s.drag_change:+.2f} % +- "
                        f"{100 * s.drag_standard_error:.2f} % (1 SE)"),
                       ("managed peak |C_L| above unmanaged", f"{s.peak_managed_above} of {s.pairs} pairs"),
                       ("verdict (95 % interval vs the 3 % bar)", s.verdict),
                       ("pairs to decide", to_decide_text(s)),
                       (f"lift change, cycles {a.early[0]}-{a.early[1]} / {a.late[0]}-{a.late[1]}",
                        f"{100 * a.change_early:+.2f} % / {100 * a.change_late:+.2f} %, growth {100 * a.growth:+.2f} % "
                        f"+- {100 * a.standard_error:.2f} % (1 SE, over {a.n_managed} pairs with per-cycle means)"
                        if math.isfinite(a.growth) else f"- ({a.n_managed} pairs with per-cycle means)")]))
        _print("wrote " + ", ".join(str(p) for p in paths))
        return 1 if (args.strict and s.verdict != "pass") else 0
    if args.suite == "hover-step-convergence":
        from .validation.hover_step_convergence import BAR_WORDS, DEFAULT_STEPS, run_study
        from .validation.hover_wake_ensemble import DATA_DIR

        steps = DEFAULT_STEPS if args.steps is None else _int_list(args.steps, "--steps")
        data_dirs = () if args.no_shipped_data else (DATA_DIR,)
        st, paths = run_study(args.out_dir, timing=args.timing, members=args.members,
                              cycles=args.cycles, steps=steps, workers=args.workers, progress=_print,
                              data_dirs=data_dirs)

        def pct(v: float, se: float) -> str:
            return f"{100 * v:+.2f} % +- {100 * se:.2f} %" if math.isfinite(v) and math.isfinite(se) else "-"

        rows = [("members complete in every arm", f"{st.members} (left out, a run diverged: {st.diverged})")]
        rows += [(f"{n} steps per cycle: mean C_L / drag coefficient",
                  f"{st.mean_lift[n]:.4f} +- {st.lift_se[n]:.4f} / {st.mean_drag[n]:.4f} +- {st.drag_se[n]:.4f} "
                  f"(1 SE); most vortices {st.max_vortices[n]}" if st.members >= 2 else "-") for n in st.steps]
        rows += [(f"{c.steps_per_cycle} against {st.reference} steps: lift / drag change",
                  f"{pct(c.lift, c.lift_se)} ({c.lift_verdict}) / {pct(c.drag, c.drag_se)} ({c.drag_verdict}); "
                  f"1 SE, batch means +- {100 * c.lift_batch_se:.2f} % / +- {100 * c.drag_batch_se:.2f} %")
                 for c in st.changes]
        rows += [(f"{c.steps_per_cycle} against {st.reference} steps: mean force (drag, lift) change",
                  f"({100 * c.force.delta[0]:+.2f} %, {100 * c.force.delta[1]:+.2f} %) of |F|, |delta| "
                  f"{100 * c.force.norm:.2f} %, 95 % ellipse {100 * c.force.nearest:.2f} .. "
                  f"{100 * c.force.farthest:.2f} % ({BAR_WORDS.get(c.force.verdict, c.force.verdict)})")
                 for c in st.changes if c.force is not None]
        chk = st.ensemble
        rows.append((f"{st.reference}-step arm against the wake ensemble's {chk.runs} stored unmanaged runs",
                     f"lift {pct(chk.lift, chk.lift_se)}, drag {pct(chk.drag, chk.drag_se)} (1 SE; no pairs)"))
        _print(_table(rows))
        _print("wrote " + ", ".join(str(p) for p in paths))
        within = all(c.lift_verdict == c.drag_verdict == "within the bar" for c in st.changes)
        return 1 if (args.strict and not within) else 0
    if args.suite == "hover-start-convergence":
        from .validation.hover_start_convergence import DEFAULT_STEPS as START_STEPS
        from .validation.hover_start_convergence import run_start_convergence, table_rows

        steps = START_STEPS if args.steps is None else _int_list(args.steps, "--steps")
        results, fig = run_start_convergence(args.out_dir, steps=steps, progress=_print)
        _print(_table([row for res in results for row in table_rows(res)]))
        _print(f"wrote {fig}")
        return 0
    if args.suite == "hover-wake-summary":
        from .validation.hover_wake_summary import write_summary

        results, md, png = write_summary(args.out_dir, progress=_print)
        _print(md.read_text())
        _print(f"wrote {md}, {png}")
        return 0
    raise ValueError(f"unknown validation suite {args.suite!r}; available: all, section, beam, robofly, "
                     "sweep-rotation, hover-wake-ensemble, hover-step-convergence, hover-start-convergence, "
                     "hover-wake-summary")


def cmd_experiment(args: argparse.Namespace) -> int:
    if args.name == "inertia-vs-aero":
        from .experiments.inertia_vs_aero import run_inertia_vs_aero

        res = run_inertia_vs_aero(args.out_dir, vehicle=args.vehicle, wingbeats=args.wingbeats, progress=_print,
                                  record=args.record)
        _print(f"wrote {res['path']}")
        return 0
    raise ValueError(f"unknown experiment {args.name!r}; available: inertia-vs-aero")


def cmd_run(args: argparse.Namespace) -> int:
    from .experiments.runner import run_scenario
    from .experiments.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.ci:
        scenario = scenario.ci_form()
    if args.duration is not None:
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise ValueError(f"--duration {args.duration} must be positive")
        scenario.duration = args.duration
        scenario.events = [e for e in scenario.events if e.time < args.duration]
    out = Path(args.out) if args.out else Path("results") / scenario.name
    res = run_scenario(scenario, out, progress=_print, record=args.record)
    sm = res.summary
    rows = [("scenario", f"{sm['name']} ({sm['aero']}, controller {sm['controller']})"),
            ("simulated", f"{sm['duration_s']:.2f} s, {sm['wingbeats']} wingbeats "
                          f"({sm['wingbeats_per_second']:.0f} wingbeats/s)"),
            ("final / max position error", f"{100 * sm['final_position_error_m']:.2f} / "
                                           f"{100 * sm['max_position_error_m']:.2f} cm"),
            ("max tilt", f"{math.degrees(sm['max_tilt_rad']):.1f} deg"),
            ("final heading", f"{math.degrees(sm['final_euler_rad'][2]):.1f} deg"),
            ("final wingbeat-mean velocity", " ".join(f"{v:+.3f}" for v in sm["final_wingbeat_mean_velocity_m_s"])
             + " m/s")]
    if "arena" in sm:
        a = sm["arena"]
        touch = "CONTACT" if a["contact"] else "no contact"
        rows.append(("obstacles", f"{a['kind']}, {a['obstacles']} obstacle(s): min clearance "
                                  f"{100 * a['min_clearance_m']:.1f} cm, {touch}"))
    rows.append(("results", f"{out} ({', '.join(sm['files'])})"))
    _print(_table(rows))
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .experiments.sweep import run_cli

    return run_cli(args, prog="fmav sweep")


def cmd_fly(args: argparse.Namespace) -> int:
    from .tasks.runner import run_episode
    from .viz.cli_commands import check_record_path

    record = check_record_path(args.record)
    res = run_episode(args.task, controller=args.controller, seed=args.seed, out=args.out,
                      task_kwargs={"aero": args.aero})
    if record is not None:  # the seeded episode again, under the rerun recorder (deterministic: the same flight)
        from .viz.scenarios import record_task_episode

        record_task_episode(args.task, record, controller=args.controller, seed=args.seed, aero=args.aero)
    rows = [("task", f"fmav/{res.task} ({args.aero})"), ("controller", res.controller), ("seed", str(res.seed)),
            ("control steps / wingbeats", f"{res.steps} / {res.wingbeats} ({res.sim_time:.2f} s simulated)"),
            ("mean reward per step", f"{res.mean_reward:.3f}"), ("ended by", res.failure or
                                                                   ("success" if res.success else "time limit")),
            ("wingbeats per wall-second", f"{res.wingbeats / max(res.wall_time, 1e-9):.1f}")]
    if res.path is not None:
        rows.append(("recording", str(res.path)))
    if record is not None:
        rows.append(("rerun recording", f"{record}  (view: rerun {record})"))
    _print(_table(rows))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fmav", description="fmav-mujoco: flapping-wing MAV simulator")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="trim the default FMAV and fly it closed loop; writes hover.png and hover.rrd")
    d.add_argument("--vehicle", default="fmav", help="preset name or MJCF path (default fmav)")
    d.add_argument("--aero", default="quasi_steady", choices=["quasi_steady", "vortex"],
                   help="aerodynamic tier (vortex: trimmed from the quasi-steady trim; minutes, not seconds)")
    d.add_argument("--duration", type=float, default=5.0, help="simulated seconds (default 5)")
    d.add_argument("--offset", type=float, default=0.01, help="initial position offset, m (default 0.01)")
    d.add_argument("--tilt", type=float, default=5.0, help="initial tilt, deg (default 5)")
    d.add_argument("--log-every", type=int, default=4, help="log every k-th physics step (default 4)")
    d.add_argument("--out-dir", default=".", help="folder for hover.png and hover.rrd (default .)")
    d.add_argument("--no-record", action="store_true", help="skip the rerun recording")
    d.add_argument("--record", default=None, metavar="PATH", help="the rerun recording (default OUT_DIR/hover.rrd)")
    d.set_defaults(func=cmd_demo)
    t = sub.add_parser("trim", help="hover trim of a vehicle with the body clamped")
    t.add_argument("--vehicle", default="fmav")
    t.add_argument("--aero", default="quasi_steady", choices=["quasi_steady"])
    t.add_argument("-v", "--verbose", action="store_true", help="print every evaluation")
    t.add_argument("--record", default=None, metavar="PATH", help="record two clamped wingbeats at the trim (.rrd)")
    t.set_defaults(func=cmd_trim)
    v = sub.add_parser("validate", help="validation cases against their references, as PNG figures")
    v.add_argument("suite", choices=["all", "section", "beam", "robofly", "sweep-rotation", "hover-wake-ensemble",
                                     "hover-step-convergence", "hover-start-convergence", "hover-wake-summary"],
                   help="all: every check and figure as one report (validation_report.md/.html/.json); section: "
                        "the 2-D point-vortex model; beam: the lumped wing beam; robofly: both aero "
                        "tiers on the Robofly (C_L, C_D vs cycle, translating wing, table); sweep-rotation: mean "
                        "lift vs rotation timing; hover-wake-ensemble: merged vs unmanaged 20-cycle 2-D hover wake "
                        "over an ensemble of rotation phases (hours; resumable); hover-step-convergence: the "
                        "unmanaged 20-cycle hover's mean forces at several time steps, over an ensemble (hours; "
                        "resumable); hover-start-convergence: the hover's first cycle from rest at 150-1800 steps "
                        "per cycle, one run each (about 2 min); hover-wake-summary: every shipped merge rule on the "
                        "20-cycle hover, from the shipped ensembles, as a table and a figure (no runs but the "
                        "fingerprint probes; seconds)")
    v.add_argument("--out-dir", default=".", help="folder for the PNGs (default .; section, beam, robofly and "
                   "sweep-rotation need it to exist, the others create it)")
    v.add_argument("--quick", action="store_true", help="all: the cheap checks and figures only (seconds)")
    v.add_argument("--strict", action="store_true", help="all: exit with status 1 if any check fails; "
                   "hover-wake-ensemble: unless the verdict is pass; hover-step-convergence: unless every "
                   "change is within the bar")
    v.add_argument("--pairs", type=int, default=None, help="hover-wake-ensemble: members with both runs (default 70, "
                   "~3 min of one core each)")
    v.add_argument("--managed", type=int, default=None, metavar="N", help="hover-wake-ensemble: members with a "
                   "managed run (default --pairs); those beyond --pairs run it alone (4-30 s each), for the managed "
                   "arm's own statistics: they do not enter the change (only complete pairs do)")
    v.add_argument("--no-shipped-data", action="store_true", help="hover-wake-ensemble, hover-step-convergence: ignore "
                   "the members shipped with the package (run or resume from --out-dir alone)")
    v.add_argument("--workers", type=int, default=None, help="hover-wake-ensemble, hover-step-convergence: worker "
                   "processes (default 1)")
    v.add_argument("--timing", default=None, choices=["advanced", "symmetric", "delayed"],
                   help="hover-wake-ensemble, hover-step-convergence: rotation timing (default advanced; "
                   "hover-start-convergence runs all three)")
    v.add_argument("--cycles", type=int, default=None, help="hover-wake-ensemble, hover-step-convergence: cycles per "
                   "run (default 20)")
    for name, kind, what in (("limit", int, "vortex count above which merging starts"),
                             ("hard", int, "vortex count above which merging no longer waits for the criterion"),
                             ("near", float, "protected distance from the plate and stroke, chords"),
                             ("gamma-max", float, "strength cap of a merged vortex, u_ref c"),
                             ("hard-rule", str, "which vortex merges above the hard count: oldest, farthest or "
                              "same_sign"),
                             ("v0", float, "tolerance of Spalart's criterion (0: merges above the hard count only)")):
        v.add_argument(f"--merge-{name}", type=kind, default=None, help=f"hover-wake-ensemble: merge variant, "
                       f"{what} (default: the check's); re-uses the stored unmanaged runs")
    v.add_argument("--members", type=int, default=None, help="hover-step-convergence: members k = 0 .. N-1 to "
                   "run at every step count (default 50; the summary takes every stored member)")
    v.add_argument("--steps", default=None, help="hover-step-convergence: steps per cycle, comma-separated, with 150 "
                   "(default 75,150,300); hover-start-convergence: multiples of 150 "
                   "(default 150,300,600,900,1200,1800)")
    v.add_argument("--merge-core-growth", action="store_true", help="hover-wake-ensemble: merge variant, a merged "
                   "vortex takes the spread of what it absorbed as its core (Amalgamation.core_growth)")
    v.set_defaults(func=cmd_validate)
    x = sub.add_parser("experiment", help="scripted experiments")
    x.add_argument("name", choices=["inertia-vs-aero"], help="inertia-vs-aero: the seed's Figure 6")
    x.add_argument("--vehicle", default="hoverfly", help="preset with a wing structure (default hoverfly)")
    x.add_argument("--wingbeats", type=int, default=2)
    x.add_argument("--out-dir", default=".")
    x.add_argument("--record", default=None, metavar="PATH", help="also write a rerun recording of the flight (.rrd)")
    x.set_defaults(func=cmd_experiment)
    r = sub.add_parser("run", help="fly a scenario file (TOML); writes states/loads CSV (+ Parquet), summary.json, "
                                        "flight.png, optionally flight.rrd")
    r.add_argument("scenario", help="scenario file (.toml), see fmav_mujoco/experiments/scenario.py")
    r.add_argument("--out", default=None, metavar="DIR", help="results folder (default results/<name>)")
    r.add_argument("--ci", action="store_true", help="the scenario's short [ci] form")
    r.add_argument("--duration", type=float, default=None, help="override the duration, s")
    r.add_argument("--record", nargs="?", const=True, default=None, metavar="PATH",
                   help="also write a rerun recording (default OUT/flight.rrd; or [output] rerun = true)")
    r.set_defaults(func=cmd_run)
    sw = sub.add_parser("sweep", help="a parametric sweep file (TOML): grid or Latin hypercube, clamped or free "
                                      "flight, local pool or Dask; resumable (one JSON per point in --out)")
    from .experiments.sweep import add_arguments as add_sweep_arguments

    add_sweep_arguments(sw)
    sw.set_defaults(func=cmd_sweep)
    fl = sub.add_parser("fly", help="fly one episode of a task suite task; writes a .npz recording")
    fl.add_argument("task", help="task name, e.g. hover_still or hover_still_ci (see fmav_mujoco.tasks.ALL_TASKS)")
    fl.add_argument("--controller", default="baseline", choices=["baseline", "random"])
    fl.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    fl.add_argument("--aero", default="quasi_steady", help="aerodynamic tier (default quasi_steady)")
    fl.add_argument("--out", default=None, help="recording path (.npz); default: none")
    fl.add_argument("--record", default=None, metavar="PATH", help="also write a rerun recording (.rrd)")
    fl.set_defaults(func=cmd_fly)
    from .viz.cli_commands import add_recording_commands

    add_recording_commands(sub)  # fmav record, fmav plot
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, RuntimeError) as exc:
        print(f"fmav {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
