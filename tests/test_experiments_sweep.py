"""Parametric sweeps: resumable point store, 2-worker pool == serial == Dask LocalCluster, Latin hypercube,
parameters beyond kinematics, free-flight points, every shipped study in its ci form, Ctrl-C keeps finished
points."""

import json
from pathlib import Path

import pytest

from fmav_mujoco.experiments.sweep import SweepSpec, grid_points, load_results, run_sweep

SPEC = SweepSpec(parameters={"pitch_phase_deg": [-20.0, 20.0], "stroke_amplitude_deg": [120.0, 140.0]},
                 settle=1, wingbeats=1)


def test_spec_validation():
    with pytest.raises(ValueError, match="unknown sweep parameter"):
        SweepSpec(parameters={"colour": [1.0]})
    with pytest.raises(ValueError, match="finite"):
        SweepSpec(parameters={"frequency": [float("nan")]})
    assert len(grid_points(SPEC)) == 4


def test_sweep_pool_resume_and_serial_agree(tmp_path):
    par = run_sweep(SPEC, tmp_path / "par", workers=2)
    assert len(par.computed) == 4 and not par.skipped
    again = run_sweep(SPEC, tmp_path / "par", workers=2)
    assert not again.computed and len(again.skipped) == 4
    assert again.results == par.results
    ser = run_sweep(SPEC, tmp_path / "ser", workers=1)
    assert ser.results == par.results  # bit-identical
    assert len(load_results(tmp_path / "par")) == 4
    lift = {tuple(r["values"].values()): r["mean_lift"] for r in par.results}
    assert lift[(20.0, 140.0)] > lift[(-20.0, 140.0)]  # advanced rotation lifts more
    assert lift[(20.0, 140.0)] > lift[(20.0, 120.0)]
    assert all(r["mean_power"] > 0 for r in par.results)


def test_interrupt_keeps_finished_points(tmp_path):
    spec = SweepSpec(parameters={"stroke_amplitude_deg": [120.0, 130.0, 140.0]}, settle=0, wingbeats=1)
    seen = []

    def stop_after_first(msg):
        if msg.startswith("  "):
            seen.append(msg)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, workers=1, progress=stop_after_first)
    stored = [p for p in tmp_path.glob("*.json") if p.name != "sweep.json"]
    assert len(stored) == 1 and json.loads(stored[0].read_text())["result"]["mean_lift"] > 0
    rest = run_sweep(spec, tmp_path, workers=1)
    assert len(rest.skipped) == 1 and len(rest.computed) == 2
    changed = SweepSpec(parameters={"stroke_amplitude_deg": [120.0]}, settle=1, wingbeats=1)
    assert len(run_sweep(changed, tmp_path, workers=1).computed) == 1  # another averaging: not reused


def test_sweep_file_errors_name_file_line_and_key(tmp_path):
    from fmav_mujoco.experiments.scenario import ScenarioError
    from fmav_mujoco.experiments.sweep import parse_sweep

    good = 'name = "s"\nwingbeats = 2\n\n[parameters]\npitch_phase_deg = {start = -30.0, stop = 30.0, num = 3}\n'
    name, spec = parse_sweep(good, "s.toml")
    assert name == "s" and spec.parameters == {"pitch_phase_deg": [-30.0, 0.0, 30.0]} and spec.wingbeats == 2
    cases = [(good.replace("pitch_phase_deg", "pitch_phaze_deg"), 5, "parameters.pitch_phaze_deg", "unknown"),
             (good.replace("wingbeats = 2", 'wingbeats = "2"'), 2, "wingbeats", "integer"),
             (good + "colour = 1\n", 6, "parameters.colour", "unknown"),
             (good.replace("num = 3", "num = 3, step = 1"), 5, "parameters.pitch_phase_deg.step", "unknown"),
             (good + "[extra]\n", 6, "extra", "unknown key")]
    for text, line, key, words in cases:
        with pytest.raises(ScenarioError) as exc:
            parse_sweep(text, "s.toml")
        assert (exc.value.line, exc.value.key) == (line, key), text
        assert f"s.toml:{line}: {key}" in str(exc.value) and words in str(exc.value)


@pytest.mark.parametrize("engine", ["local", "dask"])
def test_ctrl_c_on_the_pool_keeps_finished_points(engine, tmp_path):
    """A real SIGINT to the sweep's process group (as Ctrl-C in a terminal) on either engine: exit code
    130 at once, no traceback from any worker, the resume command printed, every stored point whole,
    and the rerun computes only the missing points."""
    if engine == "dask":
        pytest.importorskip("distributed")
    import os
    import signal
    import subprocess
    import sys
    import time

    spec_file = tmp_path / "s.toml"
    # 16 points of ~1 s each (after the workers' start-up): the SIGINT lands mid-sweep even when a
    # loaded machine starves this polling loop for a few seconds (the test stops it after one point)
    spec_file.write_text("settle = 0\nwingbeats = 100\n[parameters]\n"
                         "stroke_amplitude_deg = {start = 100.0, stop = 150.0, num = 16}\n")
    out = tmp_path / "out"
    import fmav_mujoco

    env = dict(os.environ)
    root = str(Path(fmav_mujoco.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")

    def default_sigint():
        # a test run whose launcher ignores SIGINT (GNU time does) passes that on to its children, and
        # the sweep would just run to the end: give it the default a terminal gives
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    proc = subprocess.Popen([sys.executable, "-m", "fmav_mujoco.cli", "sweep", str(spec_file), "--out", str(out),
                             "--engine", engine],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env=env, preexec_fn=default_sigint)

    def stored():
        return [p for p in out.glob("*.json") if p.name != "sweep.json"]

    try:
        deadline = time.monotonic() + 120
        while not stored() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and "interrupted" in err
    assert f"fmav sweep {spec_file} --out {out}" in err  # how to resume
    assert "Traceback" not in err
    done = stored()
    assert 1 <= len(done) < 16
    for p in done:
        assert json.loads(p.read_text())["result"]["mean_lift"] > 0
    from fmav_mujoco.experiments.sweep import load_sweep

    _, spec = load_sweep(spec_file)
    rest = run_sweep(spec, out, workers=1)
    assert len(rest.skipped) == len(done) and len(rest.computed) == 16 - len(done)


def test_one_wing_parameter_and_bad_points(tmp_path):
    one = SweepSpec(parameters={"left_stroke_amplitude_deg": [150.0]}, settle=1, wingbeats=1)
    r = run_sweep(one, tmp_path / "one", workers=1).results[0]
    assert r["mean_force"][1] < -1e-4  # more lift on the left wing only: an asymmetric side force
    bad = SweepSpec(parameters={"stroke_amplitude_deg": [120.0, 250.0]})
    with pytest.raises(ValueError, match="250.*stroke_amplitude"):
        run_sweep(bad, tmp_path / "bad", workers=2)
    assert not [p for p in (tmp_path / "bad").glob("*.json") if p.name != "sweep.json"]


# ------------------------------------------------------------------------------------ Latin hypercube
def test_latin_hypercube_one_sample_per_stratum_and_deterministic():
    import numpy as np

    from fmav_mujoco.experiments.sweep import latin_hypercube, lhs_points

    n, d = 16, 3
    u = latin_hypercube(n, d, np.random.default_rng(7))
    assert u.shape == (n, d) and np.all((u >= 0) & (u < 1))
    for j in range(d):  # exactly one sample in each stratum [k/n, (k+1)/n) of every dimension
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    assert not np.array_equal(np.argsort(u[:, 0]), np.argsort(u[:, 1]))  # independent pairings
    assert np.array_equal(u, latin_hypercube(n, d, np.random.default_rng(7)))  # same seed, same sample
    assert not np.array_equal(u, latin_hypercube(n, d, np.random.default_rng(8)))
    spec = SweepSpec(parameters={"pitch_phase_deg": [-30.0, 30.0], "frequency": [20.0, 30.0]}, sampling="lhs",
                     samples=8, seed=3)
    pts = lhs_points(spec)
    assert pts == lhs_points(spec) and len(pts) == 8
    for name, (lo, hi) in spec.parameters.items():
        x = np.array([p[name] for p in pts])
        assert sorted(np.floor((x - lo) / (hi - lo) * 8).astype(int)) == list(range(8))
    ints = lhs_points(SweepSpec(parameters={"n_strips": [4, 32]}, sampling="lhs", samples=5))
    assert all(p["n_strips"] == int(p["n_strips"]) for p in ints)  # integer parameters rounded


def test_lhs_sweep_is_resumable_by_seed(tmp_path):
    spec = SweepSpec(parameters={"stroke_amplitude_deg": [110.0, 150.0], "pitch_phase_deg": [-20.0, 20.0]},
                     sampling="lhs", samples=3, seed=5, settle=0, wingbeats=1, fixed={"steps_per_wingbeat": 100})
    first = run_sweep(spec, tmp_path, workers=1)
    assert len(first.computed) == 3
    again = run_sweep(spec, tmp_path, workers=1)
    assert not again.computed and again.results == first.results
    other = run_sweep(SweepSpec(**{**spec.__dict__, "seed": 6}), tmp_path, workers=1)
    assert len(other.computed) == 3  # another seed: other points


# ------------------------------------------------------------------------------------ engines
def test_sixteen_points_local_pool_and_dask_identical_and_resume_recomputes_nothing(tmp_path):
    """Acceptance: 16 points on the 2-process pool and on Dask's LocalCluster (2 worker processes,
    reached by its scheduler address as a remote cluster would be) give bit-identical results; a Dask
    sweep interrupted after 5 points keeps them and its resume computes only the other 11; a finished
    folder is reused whole by either engine. (The sweep's own LocalCluster is the Ctrl-C test's.)"""
    pytest.importorskip("distributed")
    import logging

    from distributed import LocalCluster

    spec = SweepSpec(parameters={"pitch_phase_deg": [-30.0, -10.0, 10.0, 30.0],
                                 "stroke_amplitude_deg": [110.0, 120.0, 130.0, 140.0]},
                     settle=0, wingbeats=1, fixed={"steps_per_wingbeat": 100})
    seen = []

    def stop_after_five(msg):
        if msg.startswith("  "):
            seen.append(msg)
            if len(seen) == 5:
                raise KeyboardInterrupt

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        where = dict(engine="dask", scheduler=cluster.scheduler_address)
        with pytest.raises(KeyboardInterrupt):
            run_sweep(spec, tmp_path / "dask", progress=stop_after_five, **where)
        stored = [p for p in (tmp_path / "dask").glob("*.json") if p.name != "sweep.json"]
        assert len(stored) == 5
        dask = run_sweep(spec, tmp_path / "dask", **where)
        assert len(dask.skipped) == 5 and len(dask.computed) == 11
        assert not run_sweep(spec, tmp_path / "dask", **where).computed
    local = run_sweep(spec, tmp_path / "local", engine="local", workers=2)
    assert len(local.computed) == 16
    assert local.results == dask.results  # bitwise: the same floats
    again = run_sweep(spec, tmp_path / "dask", engine="local", workers=2)
    assert not again.computed and again.results == local.results
    lift = {tuple(r["values"].values()): r["mean_lift"] for r in local.results}
    assert lift[(30.0, 140.0)] > lift[(-30.0, 140.0)] and lift[(30.0, 140.0)] > lift[(30.0, 110.0)]
    assert all(r["steps_per_wingbeat"] == 100 for r in local.results)


def test_engine_and_spec_errors():
    with pytest.raises(ValueError, match="engine = 'ray'"):
        SweepSpec(parameters={"frequency": [25.0]}, engine="ray")
    with pytest.raises(ValueError, match="sampling = 'sobol'"):
        SweepSpec(parameters={"frequency": [25.0]}, sampling="sobol")
    with pytest.raises(ValueError, match="'frequency'.*range"):
        SweepSpec(parameters={"frequency": [20.0, 25.0, 30.0]}, sampling="lhs", samples=4)
    with pytest.raises(ValueError, match="samples"):
        SweepSpec(parameters={"frequency": [20.0, 30.0]}, sampling="lhs")
    with pytest.raises(ValueError, match="'stiffness_scale' needs structure"):
        SweepSpec(parameters={"stiffness_scale": [1.0]})
    with pytest.raises(ValueError, match="'stroke_amplitude_deg': free flight trims"):
        SweepSpec(parameters={"stroke_amplitude_deg": [120.0]}, mode="free")
    with pytest.raises(ValueError, match="'n_strips'.*not an integer"):
        SweepSpec(parameters={"n_strips": [8.5]})
    with pytest.raises(ValueError, match="'frequency'.*must be > 0"):
        SweepSpec(parameters={"frequency": [0.0]})
    with pytest.raises(ValueError, match="fixed"):
        SweepSpec(parameters={"frequency": [25.0]}, fixed={"frequency": 20.0})
    with pytest.raises(ValueError, match="rotation timing once"):
        SweepSpec(parameters={"pitch_advance": [0.05]}, fixed={"pitch_phase_deg": 10.0})
    with pytest.raises(ValueError, match="workers"):
        run_sweep(SweepSpec(parameters={"frequency": [25.0]}), "unused", workers=3)


def test_sweep_file_errors_for_the_new_keys():
    from fmav_mujoco.experiments.scenario import ScenarioError
    from fmav_mujoco.experiments.sweep import parse_sweep

    lhs = 'sampling = "lhs"\nsamples = 4\n\n[parameters]\nfrequency = [20.0, 30.0]\n'
    name, spec = parse_sweep(lhs, "l.toml")
    assert spec.sampling == "lhs" and spec.samples == 4 and spec.parameters == {"frequency": [20.0, 30.0]}
    cases = [(lhs.replace("[20.0, 30.0]", "[20.0, 25.0, 30.0]"), 5, "parameters.frequency", "range"),
             (lhs.replace("samples = 4\n", ""), 1, "sampling", "samples = N"),
             (lhs.replace('"lhs"', '"grid"'), 2, "samples", "only for"),
             (lhs + "n_strips = [4.5, 8.0]\n", 6, "parameters.n_strips", "integer"),
             ('mode = "hover"\n[parameters]\nfrequency = [25.0]\n', 1, "mode", "allowed"),
             ('[parameters]\nstiffness_scale = [1.0]\n', 2, "parameters.stiffness_scale", "flexible"),
             ('fixed = {steps_per_wingbeat = 99.5}\n[parameters]\nfrequency = [25.0]\n', 1,
              "fixed.steps_per_wingbeat", "integer"),
             ('[parameters]\nfrequency = [25.0]\n[ci]\nduration = 1.0\n', 4, "ci.duration", "unknown")]
    for text, line, key, words in cases:
        with pytest.raises(ScenarioError) as exc:
            parse_sweep(text, "l.toml")
        assert (exc.value.line, exc.value.key) == (line, key), (text, str(exc.value))
        assert f"l.toml:{line}: {key}" in str(exc.value) and words in str(exc.value), str(exc.value)


# ------------------------------------------------------------------------------------ beyond kinematics
def _rigid_mean_lift(settle, wingbeats):
    """The rigid wing's mean lift straight from a clamped Simulator (the reference for the flexible one)."""
    from fmav_mujoco.sim import Simulator

    sim = Simulator("fmav", clamp_body=True)
    n = sim.steps_per_wingbeat
    sim.step(settle * n)
    total = 0.0
    for _ in range(wingbeats * n):
        sim.step()
        total += sim.loads.wing_array[:, 2].sum()
    return total / (wingbeats * n)


def _check_rotation_timing(points, spec):
    phase = [p["values"]["pitch_phase_deg"] for p in points]
    lift = [p["mean_lift"] for p in points]
    assert phase == sorted(phase, reverse=True)  # advanced first
    assert all(a > b for a, b in zip(lift, lift[1:])), lift  # falls from advanced to delayed rotation


def _check_amplitude_frequency(points, spec):
    ref = points[0]
    for p in points[1:]:  # quasi-steady scaling: lift ~ (amplitude x frequency)^2, within 5 %
        scale = (p["values"]["stroke_amplitude_deg"] * p["values"]["frequency"]
                 / (ref["values"]["stroke_amplitude_deg"] * ref["values"]["frequency"])) ** 2
        assert p["mean_lift"] / ref["mean_lift"] == pytest.approx(scale, rel=0.05)


def _check_wing_stiffness(points, spec):
    rigid = _rigid_mean_lift(spec.settle, spec.wingbeats)
    by = {p["values"]["stiffness_scale"]: p["mean_lift"] for p in points}
    soft, stiff = min(by), max(by)
    assert abs(by[stiff] / rigid - 1) < abs(by[soft] / rigid - 1)  # stiffer: closer to the rigid wing
    assert abs(by[stiff] / rigid - 1) < 0.02


def _check_convergence(points, spec):
    for p in points:
        assert p["n_strips"] == p["values"]["n_strips"]
        assert p["steps_per_wingbeat"] == p["values"]["steps_per_wingbeat"]
    lift = {(p["values"]["n_strips"], p["values"]["steps_per_wingbeat"]): p["mean_lift"] for p in points}
    (s1, s2), (n1, n2) = sorted({k[0] for k in lift}), sorted({k[1] for k in lift})
    assert lift[s1, n2] != lift[s2, n2] and lift[s2, n1] != lift[s2, n2]  # the parameters took effect
    assert lift[s1, n2] / lift[s2, n2] == pytest.approx(1, abs=0.005)  # strips: converged to 0.5 %
    assert lift[s2, n1] / lift[s2, n2] == pytest.approx(1, abs=0.01)   # steps: to 1 %
    # energy balance: over whole wingbeats the actuators' mean power is the air's (the wings' kinetic
    # energy returns); the aerodynamic power is converged in the step, the actuator power approaches it
    power = {(p["values"]["n_strips"], p["values"]["steps_per_wingbeat"]): p for p in points}
    coarse, fine = power[s2, n1], power[s2, n2]
    assert coarse["mean_power"] / fine["mean_power"] == pytest.approx(1, abs=0.01)
    gap = [abs(q["mean_actuator_power"] / q["mean_power"] - 1) for q in (coarse, fine)]
    assert gap[1] < gap[0] and gap[1] < 0.15


def _check_trim_frequency(points, spec):
    for p in points:
        assert not p["diverged"] and p["status"] == "ok" and p["wingbeats_flown"] == spec.settle + spec.wingbeats
        assert p["trim"]["lift_to_weight"] == pytest.approx(1.0, abs=0.002)
        assert p["max_position_error"] < 0.03 and p["max_tilt_deg"] < 10.0
        assert p["mean_lift_over_weight"] == pytest.approx(1.0, abs=0.05)
    # quasi-steady: the translational lift goes as (amplitude x frequency)^2, the rotational and added-mass
    # lift as amplitude x frequency^2 (fixed pitch amplitude). Weight = A (Phi f)^2 + B Phi f^2 with B > 0, so
    # at the higher frequency (smaller Phi) the trimmed Phi f is a little smaller than at the lower one
    phi_f = [p["trim"]["stroke_amplitude_deg"] * p["values"]["frequency"] for p in points]
    assert 0.9 < phi_f[1] / phi_f[0] < 1.0


def _check_kinematics_lhs(points, spec):
    import numpy as np

    n = len(points)
    for name, (lo, hi) in spec.parameters.items():
        x = np.array([p["values"][name] for p in points])
        assert sorted(np.floor((x - lo) / (hi - lo) * n).astype(int)) == list(range(n))


SHIPPED_CHECKS = {"rotation_timing": _check_rotation_timing, "amplitude_frequency": _check_amplitude_frequency,
                  "wing_stiffness": _check_wing_stiffness, "convergence": _check_convergence,
                  "trim_frequency": _check_trim_frequency, "kinematics_lhs": _check_kinematics_lhs}


def _shipped():
    from fmav_mujoco.experiments.sweep import shipped_sweeps

    return shipped_sweeps()


@pytest.mark.parametrize("path", _shipped(), ids=lambda p: p.stem)
def test_shipped_sweep_ci(path, tmp_path):
    """Every shipped study in its ci form (2-4 points, 1-2 averaged wingbeats): finite outputs, positive
    power, and the study's own physics check against an independent reference."""
    import math

    from fmav_mujoco.experiments.sweep import load_sweep, sweep_points

    load_sweep(path)  # the full form validates too
    name, spec = load_sweep(path, ci=True)
    assert name in SHIPPED_CHECKS, f"add a physics check for the shipped study {name}"
    assert 2 <= len(sweep_points(spec)) <= 4 and spec.wingbeats <= 2
    points = run_sweep(spec, tmp_path, workers=1).results
    for p in points:
        assert math.isfinite(p["mean_lift"]) and p["mean_power"] > 0 and p["lift_per_power"] > 0
    SHIPPED_CHECKS[name](points, spec)


@pytest.mark.parametrize("aero", ["quasi_steady", "vortex"])
def test_rotation_timing_study_lift_falls_from_advanced_to_delayed(aero, tmp_path):
    """Acceptance: the shipped rotation-timing study (its ci form: pitch phase +30, 0, -30 deg) in both
    aero tiers: mean lift falls from advanced to delayed rotation, and so does the power."""
    from dataclasses import replace

    from fmav_mujoco.experiments.sweep import load_sweep, shipped_sweeps

    path = next(p for p in shipped_sweeps() if p.stem == "rotation_timing")
    _, spec = load_sweep(path, ci=True)
    points = run_sweep(replace(spec, aero=aero), tmp_path, workers=1).results
    _check_rotation_timing(points, spec)
    power = [p["mean_power"] for p in points]
    assert power[0] > power[-1] > 0


def test_sweep_on_the_robofly_reproduces_the_validation_runs(tmp_path):
    """The sweep's pitch_advance on the Robofly (protocol R6 through ``fixed``) flies exactly the
    validation's rotation cases: its mean lift is that of ``fly_robofly`` over the same wingbeats, and
    advanced rotation lifts more than delayed (the quasi-steady tier here; the vortex tier's ordering
    is tested in test_vortex_strips)."""
    from fmav_mujoco.validation import references as ref
    from fmav_mujoco.validation import robofly as rb

    adv = ref.ROBOFLY_ROTATION_ADVANCE
    spec = SweepSpec(parameters={"pitch_advance": [adv, -adv]}, vehicle="robofly", settle=1, wingbeats=2,
                     fixed={"stroke_amplitude_deg": ref.ROBOFLY_STROKE_DEG,
                            "pitch_amplitude_deg": 90.0 - ref.ROBOFLY_ALPHA_MID_DEG})
    points = run_sweep(spec, tmp_path, workers=1).results
    cases = rb.rotation_cases()
    for p, case in zip(points, ("advanced", "delayed")):
        run = rb.fly_robofly(cases[case], n_wingbeats=3)
        n = run.steps_per_wingbeat
        assert p["mean_lift"] == pytest.approx(run.lift[n:3 * n].mean(), rel=1e-12)
        assert p["mean_lift_over_weight"] is None  # no gravity in the oil tank
    assert points[0]["mean_lift"] > points[1]["mean_lift"]


def test_free_flight_point_flags_divergence(tmp_path):
    spec = SweepSpec(parameters={"frequency": [25.0]}, mode="free", settle=3, wingbeats=1, offset=0.01,
                     max_error=0.005)
    p = run_sweep(spec, tmp_path, workers=1).results[0]
    assert p["diverged"] and p["status"] == "diverged" and "position error" in p["reason"]
    assert p["wingbeats_flown"] == 1 and p["max_position_error"] > 0.005
    assert p["mean_lift"] is None  # stopped before the averaging window


# ------------------------------------------------------------------------------------ command line
def test_fmav_sweep_command_prints_progress_and_table(tmp_path, capsys):
    from fmav_mujoco.cli import main
    from fmav_mujoco.experiments.sweep import ProgressLine, shipped_sweeps

    path = next(p for p in shipped_sweeps() if p.stem == "rotation_timing")
    out = tmp_path / "rot"
    assert main(["sweep", str(path), "--ci", "--out", str(out), "--workers", "1"]) == 0
    cap = capsys.readouterr()
    assert "3/3 points" in cap.err and "ETA" in cap.err and "elapsed" in cap.err
    assert "power, W" in cap.out and "3 computed, 0 reused" in cap.out
    assert main(["sweep", str(path), "--ci", "--out", str(out), "--workers", "1"]) == 0
    assert "0 computed, 3 reused" in capsys.readouterr().out
    assert ProgressLine.bar(4, 16, 10.0, width=8) == "[##------] 4/16 points  elapsed 10 s  ETA 30 s"
    bad = tmp_path / "bad.toml"
    bad.write_text("[parameters]\nfrequency = [25.0]\nwingbeats = 2\n")
    assert main(["sweep", str(bad)]) == 2
    assert "bad.toml:3: parameters.wingbeats: unknown sweep parameter" in capsys.readouterr().err
