"""Rerun recordings (issue 7): read back with rerun.chunk.RrdReader, wake against the simulator, determinism,
decimation, early failure on bad paths, the CLI commands and the section movie. Short clamped flights only."""

import time

import numpy as np
import pytest

from fmav_mujoco import Simulator, cli
from fmav_mujoco.viz.recorder import FlightRecorder, default_decimation, gamma_classes, read_recording

N_STEPS = 60  # 30 section steps of the vortex tier: before its amalgamation starts (at ~48)
CHOSEN_STEP = 40


def _fly(path, n=N_STEPS, capture=(), **kwargs):
    """A clamped vortex-tier flight recorded at every step; returns (sim, {step: wake}, {step: counts})."""
    sim = Simulator("fmav", aero="vortex", clamp_body=True)
    wakes, counts = {}, {}
    with FlightRecorder(sim, path, **kwargs) as rec:
        rec.record(scalars={"reward/test_term": 0.0})
        counts[0] = sim.aero.n_vortices.sum(axis=1)
        for _ in range(n):
            sim.step()
            rec.record(scalars={"reward/test_term": sim.time})
            counts[rec.step_index] = sim.aero.n_vortices.sum(axis=1)
            if rec.step_index in capture:
                wakes[rec.step_index] = sim.aero.wake_world()
                wakes[rec.step_index]["section"] = sim.aero.section_vortices(0, rec.section[1])
                wakes[rec.step_index]["strip_points"] = [w.strip_point_world.copy() for w in sim.loads.wings]
    return sim, wakes, counts


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "full.rrd"
    sim, wakes, counts = _fly(path, capture=(CHOSEN_STEP,), every=1, wake_every=1)
    return sim, path, read_recording(path), wakes, counts


def test_entity_paths_and_blueprint(full):
    sim, path, r, _, _ = full
    assert r.application_ids == ["fmav_mujoco"] and r.n_blueprints == 1
    expected = ["/world", "/world/body", "/world/body/geometry/body_visual", "/world/body/wing_left",
                "/world/body/wing_right", "/world/body/wing_left/outline", "/world/body/wing_left/strips",
                "/world/body/wing_left/geometry/wing_left_visual", "/world/wake", "/world/wake/left",
                "/world/wake/right", "/world/forces/wing_left", "/world/forces/wing_right", "/world/forces/total",
                "/world/forces/strips_left", "/section", "/section/vortices", "/section/plate", "/legend",
                "/plots/forces/lift_over_weight", "/plots/joints/stroke_left_deg",
                "/plots/tracking_error/pitch_right_deg", "/plots/sensors/gyro_x", "/plots/position/altitude",
                "/plots/attitude/roll_deg", "/plots/wake/n_vortices_left", "/plots/reward/test_term"]
    missing = [e for e in expected if e not in r.entities]
    assert not missing, (missing, r.entities)
    assert "/world/body/geometry/body_collision" not in r.entities  # collision duplicates are skipped
    legend = r.static("/legend")["TextDocument:text"][0][0]
    assert "Wake colour" in legend and "m^2/s" in legend
    assert len(r.static("/world/wake")["AnnotationContext:context"][0][0]) == 17  # 2 x 8 bins + zero


def test_time_range_and_logged_steps(full):
    sim, _, r, _, _ = full
    steps = r.index("/world/body", "Transform3D:translation")
    times = r.index("/world/body", "Transform3D:translation", timeline="sim_time")
    assert steps.tolist() == list(range(N_STEPS + 1))
    assert times[0] == 0.0 and times[-1] == pytest.approx(N_STEPS * sim.dt, abs=1e-9)
    assert len(r.column("/plots/forces/lift_over_weight", "Scalars:scalars")) == N_STEPS + 1
    assert len(r.column("/world/wake/left", "Points3D:positions")) == N_STEPS + 1


def test_wake_counts_grow_as_the_model_sheds(full):
    sim, _, r, _, counts = full
    n = sim.strips.n
    for i, side in enumerate(sim.sides):
        pos = r.column(f"/world/wake/{side}", "Points3D:positions")
        logged = np.array([len(p) for p in pos])
        steps = r.index(f"/world/wake/{side}", "Points3D:positions")
        assert logged.tolist() == [int(counts[s][i]) for s in steps]  # the simulator's own counts, every step
        assert logged[0] == 0 and logged[1] == 2 * n  # the first section step sheds two vortices per strip
        assert np.all(np.diff(logged[: 2 * 20]) >= 0)  # growing, no amalgamation yet
        # sheds two per strip per section step (every update_every physics steps), less what the plate captured
        per_section_step = (logged[-1] - logged[0]) / (N_STEPS / sim.aero.update_every) / n
        assert 1.5 < per_section_step <= 2.5
        vc = r.column(f"/plots/wake/n_vortices_{side}", "Scalars:scalars")
        assert [float(v[0]) for v in vc] == logged.tolist()


def test_wake_matches_the_simulator_at_a_chosen_step(full):
    sim, _, r, wakes, _ = full
    wake = wakes[CHOSEN_STEP]
    for i, side in enumerate(sim.sides):
        steps = r.index(f"/world/wake/{side}", "Points3D:positions").tolist()
        k = steps.index(CHOSEN_STEP)
        sel = wake["wing"] == i
        pos = r.column(f"/world/wake/{side}", "Points3D:positions")[k]
        gam = r.column(f"/world/wake/{side}", "gamma")[k]
        cls = r.column(f"/world/wake/{side}", "Points3D:class_ids")[k]
        assert pos.shape == (sel.sum(), 3)
        np.testing.assert_allclose(pos, wake["points"][sel], rtol=0, atol=1e-7)  # float32 of metres
        np.testing.assert_allclose(gam, wake["gamma"][sel], rtol=1e-6, atol=1e-9)
        assert np.array_equal(cls, gamma_classes(wake["gamma"][sel], 0.25 * np.max(sim.aero.u_ref[:sim.strips.n]
                                                                                    * sim.strips.chord)))
    zh, g, _ = wake["section"]
    steps = r.index("/section/vortices", "Points2D:positions").tolist()
    sec = r.column("/section/vortices", "Points2D:positions")[steps.index(CHOSEN_STEP)]
    assert sec.shape == (len(zh), 2)
    np.testing.assert_allclose(np.hypot(sec[:, 0], sec[:, 1]), np.abs(zh), atol=1e-7)  # a rotation of the plate frame
    np.testing.assert_allclose(r.column("/section/vortices", "gamma")[steps.index(CHOSEN_STEP)], g, rtol=1e-6)


def _rotate_xyzw(q, v):
    """Rotate vectors v (n, 3) by the unit quaternion q = (x, y, z, w)."""
    u, w = np.asarray(q[:3]), q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def test_body_and_wing_transforms_place_the_strips(full):
    """world/body and world/body/wing_<side> compose to the wing frame: strip mid-chords land on the
    simulator's own load points (world frame)."""
    sim, _, r, wakes, _ = full
    k = r.index("/world/body", "Transform3D:translation").tolist().index(CHOSEN_STEP)
    tb = r.column("/world/body", "Transform3D:translation")[k].reshape(3)
    qb = r.column("/world/body", "Transform3D:quaternion")[k].reshape(4)
    for i, side in enumerate(sim.sides):
        tw = r.column(f"/world/body/wing_{side}", "Transform3D:translation")[k].reshape(3)
        qw = r.column(f"/world/body/wing_{side}", "Transform3D:quaternion")[k].reshape(4)
        p = tb + _rotate_xyzw(qb, tw + _rotate_xyzw(qw, sim.strips.mid_chord_point))
        np.testing.assert_allclose(p, wakes[CHOSEN_STEP]["strip_points"][i], atol=1e-6)


def test_same_flight_gives_identical_logged_values(tmp_path):
    kwargs = dict(every=3, wake_every=5, wake_stride=2, max_wake_points=25)
    paths = [tmp_path / "a.rrd", tmp_path / "b.rrd"]
    for p in paths:
        _fly(p, n=30, **kwargs)
    a, b = read_recording(paths[0]), read_recording(paths[1])
    assert a.entities == b.entities
    compared = 0
    for e in a.entities:
        assert a.static(e) == b.static(e), e
        for c in sorted(a.components(e) - set(a.static(e))):
            va, vb = a.values(e, c), b.values(e, c)
            assert len(va) > 0 and va == vb, (e, c)
            compared += 1
    assert compared > 50
    # decimation: state every 3rd call (steps 0, 3, ..., 30), wake every 5th, strided and capped
    assert a.index("/world/body", "Transform3D:translation").tolist() == list(range(0, 31, 3))
    assert a.index("/world/wake/left", "Points3D:positions").tolist() == list(range(0, 31, 5))
    assert max(len(p) for p in a.column("/world/wake/left", "Points3D:positions")) <= 25


def test_defaults_and_bad_arguments(tmp_path):
    assert default_decimation(200) == (4, 20)
    sim = Simulator("fmav", aero="quasi_steady", clamp_body=True)
    with pytest.raises(ValueError, match="every"):
        FlightRecorder(sim, tmp_path / "x.rrd", every=0)
    with pytest.raises(ValueError, match="section strip"):
        FlightRecorder(Simulator("fmav", aero="vortex", clamp_body=True), tmp_path / "y.rrd", section=("left", 99))
    rec = FlightRecorder(sim, tmp_path / "qs.rrd")  # quasi-steady: no wake, no section view
    assert rec.wake_every == 0 and rec.section is None
    rec.step(8)
    rec.close()
    r = read_recording(tmp_path / "qs.rrd")
    assert "/world/wake/left" not in r.entities and "/section/vortices" not in r.entities
    assert r.index("/world/body", "Transform3D:translation").tolist() == [1, 5]  # 1st and 5th call kept (every 4)


def test_unwritable_output_fails_before_the_simulation_starts(tmp_path, capsys):
    sim = Simulator("fmav", aero="quasi_steady", clamp_body=True)
    with pytest.raises(ValueError, match="does not exist"):
        FlightRecorder(sim, tmp_path / "nope" / "flight.rrd")
    assert sim.time == 0.0
    t0 = time.perf_counter()
    assert cli.main(["record", "flap", "--out", str(tmp_path)]) == 2
    assert "it is a folder" in capsys.readouterr().err
    assert cli.main(["record", "hover", "--out", str(tmp_path / "nope" / "x.rrd")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(["demo", "--record", str(tmp_path / "nope" / "x.rrd"), "--out-dir", str(tmp_path)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(["trim", "--record", str(tmp_path / "nope" / "x.rrd")]) == 2
    assert cli.main(["experiment", "inertia-vs-aero", "--record", str(tmp_path), "--out-dir", str(tmp_path)]) == 2
    assert "it is a folder" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 10.0  # all failed before any trim or flight
    assert not list(tmp_path.glob("*.rrd")) and not list(tmp_path.glob("*.png"))


def test_cli_record_flap(tmp_path, capsys):
    out = tmp_path / "flap.rrd"
    assert cli.main(["record", "flap", "--out", str(out), "--wingbeats", "0.25", "--wake-every", "10"]) == 0
    assert "wrote" in capsys.readouterr().out
    r = read_recording(out)
    assert r.index("/world/body", "Transform3D:translation").tolist() == list(range(0, 51, 4))
    assert r.index("/world/wake/left", "Points3D:positions").tolist() == list(range(0, 51, 10))
    assert "/plots/forces/lift_over_weight" in r.entities


def test_cli_rejects_unknown_scenario(tmp_path, capsys):
    assert cli.main(["record", "loop_the_loop", "--out", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario or task" in err and "flap" in err


def test_flexible_wing_split_is_recorded(tmp_path):
    sim = Simulator("hoverfly", clamp_body=True, structure="flexible")
    with FlightRecorder(sim, tmp_path / "flex.rrd", every=1) as rec:
        rec.record()
        splits = []
        for _ in range(5):
            sim.step()
            rec.record()
            splits.append(sim.structure.split.copy())
    r = read_recording(tmp_path / "flex.rrd")
    for j, name in enumerate(("F1", "F2", "A")):
        v = [float(x[0]) for x in r.column(f"/plots/structure/{name}_left", "Scalars:scalars")][1:]
        np.testing.assert_allclose(v, [s[0, j] for s in splits], rtol=1e-12)


def test_section_wake_movie(tmp_path, capsys):
    rc = cli.main(["plot", "section-wake", "--out-dir", str(tmp_path), "--frames", "3", "--warmup", "0.1",
                   "--record", str(tmp_path / "movie.rrd")])
    assert rc == 0
    pngs = sorted(tmp_path.glob("section_wake_*.png"))
    assert len(pngs) == 3 and all(p.stat().st_size > 10_000 for p in pngs)
    from PIL import Image

    with Image.open(tmp_path / "section_wake.gif") as im:
        assert im.n_frames == 3
    assert "/section/vortices" in read_recording(tmp_path / "movie.rrd").entities


def test_task_hook(tmp_path):
    from fmav_mujoco.viz.scenarios import _tasks_module, record_task_episode

    mod = _tasks_module()
    if mod is None or ("fmav", "hover_still_ci") not in getattr(mod, "ALL_TASKS", ()):
        pytest.skip("the dm-control task suite does not load")
    rec, steps = record_task_episode("hover_still_ci", tmp_path / "task.rrd", controller="baseline", wingbeats=2,
                                     every=10)
    sim = rec.sim
    n_sub = sim.steps_per_wingbeat  # the suite's control step is one wingbeat
    r = read_recording(tmp_path / "task.rrd")
    terms = [e for e in r.entities if e.startswith("/plots/reward/")]
    assert "/plots/reward/total" in terms and len(terms) >= 2
    # physics-step resolution through the after_substep hook: the reset, then every 10th sub-step
    assert r.index("/world/body", "Transform3D:translation").tolist() == list(range(0, steps * n_sub + 1, 10))
    assert rec.rows_written == steps * n_sub // 10 + 1
    assert r.index("/plots/reward/total", "Scalars:scalars").tolist() == [n_sub * (k + 1) for k in range(steps)]


def test_rerun_cli_finds_the_two_files_identical(tmp_path):
    """`rerun rrd compare` (the data, ignoring row ids) agrees: the same flight twice is the same recording."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not Path(exe).exists():
        pytest.skip("the rerun CLI is not installed")
    paths = []
    for d in ("one", "two"):
        (tmp_path / d).mkdir()
        paths.append(tmp_path / d / "flight.rrd")  # same file name: same recording id
        _fly(paths[-1], n=12, every=2, wake_every=3)
    out = subprocess.run([exe, "rrd", "compare", str(paths[0]), str(paths[1])], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


def test_dataframe_path_if_datafusion_is_installed(full):
    """The optional dataframe read path (``rerun-sdk[catalog]``); the chunk-level reader above needs nothing extra."""
    pytest.importorskip("datafusion")
    from rerun.chunk import RrdReader

    _, path, _, _, _ = full
    store = RrdReader(str(path)).stream().collect()
    df = store.reader(index="step", contents="/plots/forces/lift_over_weight").to_pandas()
    assert len(df) == N_STEPS + 1 and "/plots/forces/lift_over_weight:Scalars:scalars" in df.columns
