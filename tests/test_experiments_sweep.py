"""Parametric sweeps: resumable point store, 2-worker pool == serial, Ctrl-C keeps finished points."""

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


def test_shipped_sweeps_ci(tmp_path):
    """Both shipped studies in their ci form: lift rises with advanced rotation and with (amplitude x
    frequency)^2 (the quasi-steady scaling, within 5 %)."""
    from fmav_mujoco.experiments.sweep import load_sweep, shipped_sweeps

    files = {p.stem: p for p in shipped_sweeps()}
    assert {"rotation_timing", "amplitude_frequency"} <= set(files)
    for p in files.values():
        load_sweep(p)  # the full form validates too
    _, rot = load_sweep(files["rotation_timing"], ci=True)
    r = run_sweep(rot, tmp_path / "rot", workers=2).results
    assert r[1]["values"]["pitch_phase_deg"] > r[0]["values"]["pitch_phase_deg"]
    assert r[1]["mean_lift"] > r[0]["mean_lift"] > 0
    _, af = load_sweep(files["amplitude_frequency"], ci=True)
    pts = run_sweep(af, tmp_path / "af", workers=2).results
    assert len(pts) == 4
    ref = pts[0]
    for p in pts[1:]:
        scale = (p["values"]["stroke_amplitude_deg"] * p["values"]["frequency"]
                 / (ref["values"]["stroke_amplitude_deg"] * ref["values"]["frequency"])) ** 2
        assert p["mean_lift"] / ref["mean_lift"] == pytest.approx(scale, rel=0.05)


def test_ctrl_c_on_the_pool_keeps_finished_points(tmp_path):
    """A real SIGINT to the sweep's process group (as Ctrl-C in a terminal): exit code 130 at once,
    every stored point whole, and the rerun computes only the missing points."""
    import os
    import signal
    import subprocess
    import sys
    import time

    spec_file = tmp_path / "s.toml"
    spec_file.write_text("settle = 0\nwingbeats = 1\n[parameters]\n"
                         "stroke_amplitude_deg = {start = 100.0, stop = 150.0, num = 8}\n")
    out = tmp_path / "out"
    import fmav_mujoco

    env = dict(os.environ)
    root = str(Path(fmav_mujoco.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    proc = subprocess.Popen([sys.executable, "-m", "fmav_mujoco.experiments.sweep", str(spec_file), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env=env)

    def stored():
        return [p for p in out.glob("*.json") if p.name != "sweep.json"]

    try:
        deadline = time.monotonic() + 60
        while not stored() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and "interrupted" in err
    done = stored()
    assert 1 <= len(done) < 8
    for p in done:
        assert json.loads(p.read_text())["result"]["mean_lift"] > 0
    from fmav_mujoco.experiments.sweep import load_sweep

    _, spec = load_sweep(spec_file)
    rest = run_sweep(spec, out, workers=1)
    assert len(rest.skipped) == len(done) and len(rest.computed) == 8 - len(done)


def test_one_wing_parameter_and_bad_points(tmp_path):
    one = SweepSpec(parameters={"left_stroke_amplitude_deg": [150.0]}, settle=1, wingbeats=1)
    r = run_sweep(one, tmp_path / "one", workers=1).results[0]
    assert r["mean_force"][1] < -1e-4  # more lift on the left wing only: an asymmetric side force
    bad = SweepSpec(parameters={"stroke_amplitude_deg": [120.0, 250.0]})
    with pytest.raises(ValueError, match="250.*stroke_amplitude"):
        run_sweep(bad, tmp_path / "bad", workers=2)
    assert not [p for p in (tmp_path / "bad").glob("*.json") if p.name != "sweep.json"]
