"""Scenario files: validation with file/line/key errors, and every shipped scenario in its ci form."""

import json
import math

import numpy as np
import pytest

from fmav_mujoco.experiments.runner import LOAD_COLUMNS, STATE_COLUMNS, run_scenario
from fmav_mujoco.experiments.scenario import (ScenarioError, key_lines, load_scenario, parse_scenario,
                                              shipped_scenarios)

GOOD = """\
name = "t"
duration = 1.0

[initial]
offset = [0.0, 0.0, 0.01]
tilt_deg = 2.0

[controller]
type = "hover"

[[events]]
time = 0.1
type = "gust"
force = [0.0, 0.01, 0.0]
duration = 0.02

[[events]]
time = 0.3
type = "kinematics"
wing = "left"
parameter = "stroke_amplitude"
change_deg = 5.0
wingbeats = 3
"""


def _error(text: str, tmp_path) -> ScenarioError:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(p)
    return exc.value


def test_good_scenario_parses_to_si():
    s = parse_scenario(GOOD, "good.toml")
    assert s.duration == 1.0 and s.offset == (0.0, 0.0, 0.01)
    assert s.tilt == pytest.approx(math.radians(2.0))
    assert [e.kind for e in s.events] == ["gust", "kinematics"]
    assert s.events[1].change == pytest.approx(math.radians(5.0)) and s.events[1].wingbeats == 3
    assert s.events[0].line == 11 and s.events[1].line == 17


def test_key_lines():
    lines = key_lines(GOOD)
    assert lines[("duration",)] == 2
    assert lines[("initial", "tilt_deg")] == 6
    assert lines[("events", 1, "change_deg")] == 22


def test_unknown_key_names_file_line_and_key(tmp_path):
    e = _error(GOOD.replace("tilt_deg = 2.0", "tilt_degs = 2.0"), tmp_path)
    assert (e.line, e.key) == (6, "initial.tilt_degs")
    assert "bad.toml:6" in str(e) and "initial.tilt_degs" in str(e) and "unknown key" in str(e)
    e = _error(GOOD + "colour = 3\n", tmp_path)  # after [[events]]: a key of the last event
    assert e.key == "events[1].colour" and e.line == GOOD.count("\n") + 1


def test_wrong_type(tmp_path):
    e = _error(GOOD.replace("duration = 1.0", 'duration = "long"'), tmp_path)
    assert (e.line, e.key) == (2, "duration") and "must be a number" in str(e)
    e = _error(GOOD.replace("force = [0.0, 0.01, 0.0]", "force = [0.0, 0.01]"), tmp_path)
    assert (e.line, e.key) == (14, "events[0].force")
    e = _error(GOOD.replace("wingbeats = 3", "wingbeats = 2.5"), tmp_path)
    assert (e.line, e.key) == (23, "events[1].wingbeats") and "integer" in str(e)


def test_time_going_backwards(tmp_path):
    e = _error(GOOD.replace("time = 0.3", "time = 0.05"), tmp_path)
    assert (e.line, e.key) == (18, "events[1].time") and "backwards" in str(e)


def test_other_errors(tmp_path):
    e = _error(GOOD.replace('parameter = "stroke_amplitude"', 'parameter = "colour"'), tmp_path)
    assert e.line == 21 and e.key == "events[1].parameter"
    e = _error(GOOD.replace("change_deg = 5.0", "change = 0.1"), tmp_path)
    assert e.key == "events[1].change" and "change_deg" in str(e)
    e = _error(GOOD.replace("time = 0.3", "time = 3.0"), tmp_path)
    assert e.key == "events[1].time" and "before the end" in str(e)
    e = _error(GOOD.replace('type = "hover"', 'type = "pid"'), tmp_path)
    assert (e.line, e.key) == (9, "controller.type")
    e = _error(GOOD.replace("duration = 1.0\n", "duration = 1.0\nduration = 2.0\n"), tmp_path)
    assert e.line == 3 and "not valid TOML" in str(e)
    e = _error(GOOD.replace('name = "t"\n', 'name = "t"\naero = "cfd"\n'), tmp_path)
    assert (e.line, e.key) == (2, "aero")


def test_shipped_scenarios_exist_and_parse():
    names = {p.stem for p in shipped_scenarios()}
    assert {"gust_recovery", "climb", "amplitude_pulse", "yaw_saccade", "forward_acceleration",
            "corridor_transit"} <= names
    assert names == set(PHYSICS), "every shipped scenario needs a physical check in PHYSICS"
    for p in shipped_scenarios():
        s = load_scenario(p)
        assert s.ci and s.ci_form().duration < s.duration


def _wingbeat_mean_velocity(res, t_end, period=0.04):
    """Mean velocity (m/s, world) over the wingbeat ending at t_end, from the positions."""
    S = res.states
    i1 = int(np.searchsorted(S[:, 0], t_end - 1e-9))
    i0 = int(np.searchsorted(S[:, 0], t_end - period - 1e-9))
    return (S[i1, 1:4] - S[i0, 1:4]) / (S[i1, 0] - S[i0, 0])


def _rel(res):
    """Positions relative to the start set point, m."""
    return res.states[:, 1:4] - res.states[0, 13:16]


def _gust_recovery(res, s, trim):
    y = _rel(res)[:, 1]
    assert y.max() > 0.015  # the +y gust (0.012 N for 0.04 s) pushes the body sideways ...
    assert _wingbeat_mean_velocity(res, s.duration)[1] < 0.0  # ... and the controller pulls it back
    assert res.summary["max_position_error_m"] < 0.05


def _climb(res, s, trim):
    dz = _rel(res)[:, 2]
    assert 0.03 < dz[-1] < 0.06  # the 5 cm step: most of it climbed by the end of the ci form, no big overshoot


def _amplitude_pulse(res, s, trim):
    import dataclasses

    calm = dataclasses.replace(s, events=[dataclasses.replace(e, change=0.0) for e in s.events])
    ref = run_scenario(calm, None, trim_result=trim)
    t = res.states[:, 0]
    w = (t > 0.2) & (t < 0.36)
    # more left amplitude, more left lift: the body rolls right-side down (+x) against the calm twin
    assert (res.states[w, 4] - ref.states[w, 4]).max() > np.radians(1.0)


def _yaw_saccade(res, s, trim):
    yaw = res.column("yaw")
    assert abs(np.degrees(yaw[-1]) - 90.0) < 5.0  # the heading reaches 90 deg within 5 deg ...
    assert np.degrees(yaw.max()) < 100.0          # ... without overshooting by more than 10 deg
    assert res.summary["max_position_error_m"] < 0.04 and res.summary["max_tilt_rad"] < np.radians(15)


def _forward_acceleration(res, s, trim):
    v_end = _wingbeat_mean_velocity(res, s.duration)
    v_start = _wingbeat_mean_velocity(res, 0.1)
    assert abs(v_end[0] - 0.3) < 0.05 and v_end[0] - v_start[0] > 0.2  # forward speed rises to the set point
    assert abs(_rel(res)[-1, 2]) < 0.02 and abs(_rel(res)[-1, 1]) < 0.02  # holding height and line
    assert res.column("setpoint_vx")[-1] == pytest.approx(0.3)


def _corridor_transit(res, s, trim):
    arena = res.summary["arena"]
    assert arena["kind"] == "corridor" and arena["obstacles"] == 2
    assert not arena["contact"] and arena["min_clearance_m"] > 0.05  # no wall contact, 5 cm to spare
    assert res.column("clearance").min() == pytest.approx(arena["min_clearance_m"], abs=0.02)
    assert _rel(res)[-1, 0] > 0.2 and _wingbeat_mean_velocity(res, s.duration)[0] > 0.2  # it flies along


#: scenario name -> physical check of its ci form (res, scenario, trim)
PHYSICS = {"gust_recovery": _gust_recovery, "climb": _climb, "amplitude_pulse": _amplitude_pulse,
           "yaw_saccade": _yaw_saccade, "forward_acceleration": _forward_acceleration,
           "corridor_transit": _corridor_transit}


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda p: p.stem)
def test_shipped_scenario_ci_runs(path, fmav_trim, tmp_path):
    s = load_scenario(path).ci_form()
    res = run_scenario(s, tmp_path / s.name, trim_result=fmav_trim)
    for f in ("states.csv", "loads.csv", "summary.json", "flight.png"):
        assert (tmp_path / s.name / f).stat().st_size > 0
    sm = json.loads((tmp_path / s.name / "summary.json").read_text())
    assert sm["name"] == s.name and sm["wingbeats"] == round(s.duration * 25)
    assert np.all(np.isfinite(res.states)) and res.states.shape[1] == len(res.state_columns)
    assert res.state_columns[:20] == tuple(STATE_COLUMNS) and len(STATE_COLUMNS) == 20
    assert sm["max_position_error_m"] < 0.1 and sm["max_tilt_rad"] < math.radians(30)
    assert len(sm["events"]) == len(s.events) + sum(e.kind == "kinematics" and e.wingbeats > 0 for e in s.events)
    PHYSICS[s.name](res, s, fmav_trim)


def test_events_act(fmav_trim):
    """A gust pushes the body along it; a set-point step moves it; a kinematic pulse is applied and
    removed on whole wingbeats; and a run is deterministic."""
    s = parse_scenario(GOOD.replace("duration = 1.0", "duration = 0.5").replace("tilt_deg = 2.0", "tilt_deg = 0.0")
                       .replace("offset = [0.0, 0.0, 0.01]", "offset = [0.0, 0.0, 0.0]"), "g.toml")
    a = run_scenario(s, None, trim_result=fmav_trim)
    calm = parse_scenario(GOOD.replace("duration = 1.0", "duration = 0.5").replace("tilt_deg = 2.0", "tilt_deg = 0.0")
                          .replace("offset = [0.0, 0.0, 0.01]", "offset = [0.0, 0.0, 0.0]")
                          .replace("force = [0.0, 0.01, 0.0]", "force = [0.0, 0.0, 0.0]"), "c.toml")
    b = run_scenario(calm, None, trim_result=fmav_trim)
    k = np.searchsorted(a.states[:, 0], 0.25)
    assert a.states[k, 8] - b.states[k, 8] > 0.02  # vy: 0.01 N x 0.02 s / 4 g = 0.05 m/s impulse
    assert np.any(a.loads[:, 7] == 0.01) and np.all(b.loads[:, 6:] == 0)
    kin = [e for e in a.summary["events"] if e["type"].startswith("kinematics")]
    assert kin[1]["wingbeat"] - kin[0]["wingbeat"] == 3
    again = run_scenario(s, None, trim_result=fmav_trim)
    assert np.array_equal(again.states, a.states)


def test_cli_run_reports_a_malformed_file(tmp_path, capsys):
    from fmav_mujoco.cli import main

    p = tmp_path / "bad.toml"
    p.write_text(GOOD.replace("time = 0.3", "time = 0.05"))
    assert main(["run", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml:18: events[1].time" in err and "backwards" in err
    assert not (tmp_path / "out").exists()


def test_cli_run_writes_the_results_folder(tmp_path, capsys):
    from fmav_mujoco.cli import main

    path = next(p for p in shipped_scenarios() if p.stem == "climb")
    assert main(["run", str(path), "--ci", "--duration", "0.12", "--out", str(tmp_path / "climb")]) == 0
    sm = json.loads((tmp_path / "climb" / "summary.json").read_text())
    assert sm["wingbeats"] == 3 and sm["final_setpoint_m"][2] - sm["start_setpoint_m"][2] == pytest.approx(0.05)
    assert (tmp_path / "climb" / "flight.png").exists() and "results" in capsys.readouterr().out


def test_open_loop_kinematic_change(fmav_trim):
    """Without a controller the trim wingbeat is flown and the change rides on top of it."""
    text = GOOD.replace('type = "hover"', 'type = "none"').replace("duration = 1.0", "duration = 0.2") \
        .replace("time = 0.1\ntype = \"gust\"", "time = 0.01\ntype = \"gust\"").replace("time = 0.3", "time = 0.05")
    s = parse_scenario(text, "open.toml")
    res = run_scenario(s, None, trim_result=fmav_trim)
    assert res.summary["controller"] == "none"
    assert [e["wingbeat"] for e in res.summary["events"] if e["type"].startswith("kinematics")] == [2, 5]
    same = run_scenario(parse_scenario(text.replace("change_deg = 5.0", "change_deg = 0.0"), "o.toml"), None,
                        trim_result=fmav_trim)
    k = np.searchsorted(res.states[:, 0], 0.1 - 1e-9)  # taken up at the mid-wingbeat stroke reversal (0.1 s)
    assert np.array_equal(res.states[:k, 4], same.states[:k, 4])
    # more lift on the left (+y) wing rolls the body about +x
    assert res.states[-1, 4] - same.states[-1, 4] > 0.05 and res.states[-1, 10] > 1.0


def test_kinematic_change_out_of_range_names_the_event(fmav_trim):
    s = parse_scenario(GOOD.replace("change_deg = 5.0", "change_deg = 90.0"), "far.toml")
    with pytest.raises(ScenarioError, match=r"far.toml:17: events\[1\]: .*out of range"):
        run_scenario(s, None, trim_result=fmav_trim)


def test_line_finding_survives_brackets_in_strings_and_multiline_values(tmp_path):
    text = GOOD.replace('name = "t"', 'name = "t [draft # 1"\ndescription = \'}{\'') \
        .replace("offset = [0.0, 0.0, 0.01]", "offset = [\n  0.0,\n  0.0,  # [\n  0.01,\n]")
    lines = key_lines(text)
    assert lines[("initial", "tilt_deg")] == 11 and lines[("events", 1, "time")] == 23
    e = _error(text.replace("tilt_deg = 2.0", "tilt = 2.0"), tmp_path)
    assert (e.line, e.key) == (11, "initial.tilt")


def test_event_timing(fmav_trim):
    """A change at t = 0 flies from the first wingbeat; a set point queued after it is not delayed."""
    text = ('duration = 0.12\n[[events]]\ntime = 0.0\ntype = "kinematics"\nparameter = "stroke_amplitude"\n'
            'change_deg = 3.0\nwingbeats = 2\n[[events]]\ntime = 0.01\ntype = "setpoint"\n'
            'position = [0.0, 0.0, 0.01]\n')
    log = run_scenario(parse_scenario(text, "t.toml"), None, trim_result=fmav_trim).summary["events"]
    assert [(e["type"], e.get("wingbeat")) for e in log] == [("kinematics", 0), ("setpoint", None),
                                                            ("kinematics_end", 2)]
    assert log[1]["applied_at"] == pytest.approx(0.01, abs=2e-4)


MOVES = """\
name = "moves"
duration = 0.4

[arena]
kind = "corridor"
half_width = 0.2

[[obstacles]]
type = "cylinder"
position = [0.3, 0.1, 0.2]
size = [0.01, 0.2]

[output]
rerun = false

[[events]]
time = 0.05
type = "setpoint"
yaw_deg = 30.0
ramp = 0.1

[[events]]
time = 0.2
type = "velocity"
velocity = [0.2, 0.0, 0.0]
ramp = 0.1
"""


def test_new_commands_parse_to_si():
    s = parse_scenario(MOVES, "moves.toml")
    yaw, vel = s.events
    assert (yaw.kind, yaw.yaw, yaw.ramp, yaw.line) == ("setpoint", pytest.approx(math.radians(30.0)), 0.1, 16)
    assert (vel.kind, vel.velocity, vel.ramp, vel.line) == ("velocity", (0.2, 0.0, 0.0), 0.1, 22)
    assert s.arena.kind == "corridor" and s.arena.half_width == 0.2 and s.arena.length == 1.6
    assert s.obstacles[0].shape == "cylinder" and s.obstacles[0].size == (0.01, 0.2)
    assert s.rerun is False and s.parquet is True


@pytest.mark.parametrize("old, new, line, key, words", [
    # unknown keys
    ("ramp = 0.1\n\n[[events]]\ntime = 0.2", "rmap = 0.1\n\n[[events]]\ntime = 0.2", 20, "events[0].rmap",
     "unknown key"),
    ("velocity = [0.2, 0.0, 0.0]", "speed = [0.2, 0.0, 0.0]", 25, "events[1].speed", "unknown key"),
    ("half_width = 0.2", "halfwidth = 0.2", 6, "arena.halfwidth", "unknown key"),
    ("size = [0.01, 0.2]", "radius = 0.01", 11, "obstacles[0].radius", "unknown key"),
    ("rerun = false", "rerrun = false", 14, "output.rerrun", "unknown key"),
    # wrong types
    ("ramp = 0.1\n\n[[events]]\ntime = 0.2", 'ramp = "slow"\n\n[[events]]\ntime = 0.2', 20, "events[0].ramp",
     "must be a number"),
    ("velocity = [0.2, 0.0, 0.0]", "velocity = 0.2", 25, "events[1].velocity", "list of 3"),
    ("yaw_deg = 30.0", 'yaw_deg = "north"', 19, "events[0].yaw_deg", "must be a number"),
    ("half_width = 0.2", "half_width = [0.2]", 6, "arena.half_width", "must be a number"),
    ("size = [0.01, 0.2]", "size = [0.01, 0.2, 0.3]", 11, "obstacles[0].size", "list of 2"),
    ("rerun = false", "rerun = 1", 14, "output.rerun", "true or false"),
    # time going backwards, and other bad values
    ("time = 0.2", "time = 0.01", 23, "events[1].time", "backwards"),
    ("ramp = 0.1\n\n[[events]]\ntime = 0.2", "ramp = -0.1\n\n[[events]]\ntime = 0.2", 20, "events[0].ramp",
     "outside"),
    ("velocity = [0.2, 0.0, 0.0]\nramp = 0.1", "velocity = [0.2, 0.0, 0.0]\nramp = 0.3", 26, "events[1].ramp",
     "ends after the flight"),
    ("velocity = [0.2, 0.0, 0.0]", "velocity = [20.0, 0.0, 0.0]", 25, "events[1].velocity", "faster"),
    ('kind = "corridor"', 'kind = "maze"', 5, "arena.kind", "allowed"),
    ("half_width = 0.2", "half_width = -0.2", 6, "arena.half_width", "positive"),
    ('type = "cylinder"', 'type = "cone"', 9, "obstacles[0].type", "allowed"),
    ("size = [0.01, 0.2]", "size = [0.01, 0.0]", 11, "obstacles[0].size", "positive"),
])
def test_new_commands_fail_with_file_line_and_key(tmp_path, old, new, line, key, words):
    assert old in MOVES
    e = _error(MOVES.replace(old, new, 1), tmp_path)
    assert (e.line, e.key) == (line, key), str(e)
    assert f"bad.toml:{line}: {key}" in str(e) and words in str(e)


def test_velocity_event_without_velocity_and_without_controller(tmp_path):
    e = _error(MOVES.replace("velocity = [0.2, 0.0, 0.0]\n", ""), tmp_path)
    assert (e.line, e.key) == (22, "events[1].velocity") and "missing" in str(e)
    e = _error(MOVES.replace("[output]", '[controller]\ntype = "none"\n\n[output]'), tmp_path)
    assert e.key == "events[0]" and "needs a controller" in str(e)


def test_ramps_and_velocity_commands_move_the_set_point(fmav_trim):
    """A ramped yaw set point moves linearly over its ramp; a velocity command ramps the velocity set
    point and the position set point moves with it (its integral)."""
    s = parse_scenario(MOVES, "moves.toml")
    res = run_scenario(s, None, trim_result=fmav_trim)
    t = res.column("t")
    yaw_sp = res.column("setpoint_yaw")
    mid = np.searchsorted(t, 0.1 - 1e-9)
    assert yaw_sp[mid] == pytest.approx(math.radians(15.0), abs=math.radians(0.5))  # half-way up the ramp
    assert yaw_sp[-1] == pytest.approx(math.radians(30.0))
    vx = res.column("setpoint_vx")
    assert vx[np.searchsorted(t, 0.25 - 1e-9)] == pytest.approx(0.1, abs=0.005) and vx[-1] == pytest.approx(0.2)
    sx = res.column("setpoint_x") - res.column("setpoint_x")[0]
    # 0.1 s of ramp (0.01 m) then 0.1 s at 0.2 m/s (0.02 m)
    assert sx[-1] == pytest.approx(0.03, abs=1e-3)
    assert res.summary["arena"]["obstacles"] == 3 and "clearance" in res.state_columns
    # the body turns toward the new heading
    assert res.column("yaw")[-1] > math.radians(10.0)


def test_a_corridor_narrower_than_the_wings_reports_contact(fmav_trim):
    text = MOVES.replace("half_width = 0.2", "half_width = 0.05").replace("duration = 0.4", "duration = 0.3")
    res = run_scenario(parse_scenario(text, "narrow.toml"), None, trim_result=fmav_trim)
    arena = res.summary["arena"]
    assert arena["contact"] and arena["min_clearance_m"] < 0
    assert arena["first_contact_s"] == pytest.approx(0.0, abs=1e-3)


def test_results_folder_csv_parquet_and_rerun_recording(fmav_trim, tmp_path):
    import csv

    from fmav_mujoco.viz.recorder import read_recording

    text = MOVES.replace("duration = 0.4", "duration = 0.08").replace("rerun = false", "rerun = true")
    text = text[:text.index("[[events]]")]
    res = run_scenario(parse_scenario(text, "rec.toml"), tmp_path / "rec", trim_result=fmav_trim)
    out = tmp_path / "rec"
    with open(out / "states.csv") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == res.state_columns and len(rows) - 1 == len(res.states)
    np.testing.assert_allclose(np.array(rows[1:], dtype=float), res.states, rtol=1e-8, atol=1e-12)
    with open(out / "loads.csv") as fh:
        assert next(csv.reader(fh)) == LOAD_COLUMNS
    sm = json.loads((out / "summary.json").read_text())
    assert "states.csv" in sm["files"] and "flight.rrd" in sm["files"] and res.recording == out / "flight.rrd"
    r = read_recording(out / "flight.rrd")
    assert "/world/body" in r.entities and "/world/obstacles/scenario_wall_left" in r.entities
    assert "/plots/setpoint/yaw_deg" in r.entities
    steps = r.index("/world/body", "Transform3D:translation")
    assert steps[0] == 0 and steps[-1] <= 400 and len(steps) > 10  # 0.08 s = 400 physics steps, decimated


def test_parquet_tables_equal_the_csv(fmav_trim, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    text = MOVES.replace("duration = 0.4", "duration = 0.04")
    text = text[:text.index("[[events]]")]
    res = run_scenario(parse_scenario(text, "pq.toml"), tmp_path / "pq", trim_result=fmav_trim, plot=False)
    states = pq.read_table(tmp_path / "pq" / "states.parquet")
    assert tuple(states.column_names) == res.state_columns
    np.testing.assert_array_equal(np.column_stack([states.column(c).to_numpy() for c in res.state_columns]),
                                  res.states)
    assert pq.read_table(tmp_path / "pq" / "loads.parquet").column_names == LOAD_COLUMNS
    off = text.replace("rerun = false", "rerun = false\nparquet = false")
    run_scenario(parse_scenario(off, "csv.toml"), tmp_path / "csv", trim_result=fmav_trim, plot=False)
    assert (tmp_path / "csv" / "states.csv").exists() and not (tmp_path / "csv" / "states.parquet").exists()


def test_cli_run_record_flag(tmp_path, capsys, monkeypatch, fmav_trim):
    from fmav_mujoco.cli import main
    from fmav_mujoco.experiments import runner

    monkeypatch.setattr(runner, "_trim_for", lambda s, say: fmav_trim)  # the session's trim (the CLI's own: above)
    path = next(p for p in shipped_scenarios() if p.stem == "yaw_saccade")
    assert main(["run", str(path), "--duration", "0.04", "--record", "--out", str(tmp_path / "yaw")]) == 0
    assert (tmp_path / "yaw" / "flight.rrd").stat().st_size > 0
    assert "flight.rrd" in capsys.readouterr().out


def test_a_yaw_ramp_turns_the_short_way_round():
    """A heading set point ramped from 170 to -170 deg turns 20 deg through 180, not 340 through 0."""
    from types import SimpleNamespace

    from fmav_mujoco.experiments.runner import _Timeline
    from fmav_mujoco.experiments.scenario import Event

    sim = SimpleNamespace(time=0.0, dt=0.01, on_half_wingbeat=[])
    ctl = SimpleNamespace(setpoint=np.zeros(3), yaw_setpoint=math.radians(170.0), velocity_setpoint=np.zeros(3))
    tl = _Timeline(sim, ctl, [Event(time=0.0, kind="setpoint", yaw=math.radians(-170.0), ramp=1.0)], np.zeros((2, 11)))
    seen = []
    for i in range(101):
        sim.time = i * 0.01
        tl.setpoints()
        seen.append(ctl.yaw_setpoint)
    assert math.degrees(max(seen) - min(seen)) == pytest.approx(20.0)
    assert math.cos(seen[-1]) == pytest.approx(math.cos(math.radians(-170.0)))
    assert math.sin(seen[-1]) == pytest.approx(math.sin(math.radians(-170.0)))
