"""Scenario files: validation with file/line/key errors, and every shipped scenario in its ci form."""

import json
import math

import numpy as np
import pytest

from fmav_mujoco.experiments.runner import run_scenario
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
    assert {"gust_recovery", "climb", "amplitude_pulse"} <= names
    for p in shipped_scenarios():
        s = load_scenario(p)
        assert s.ci and s.ci_form().duration < s.duration


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda p: p.stem)
def test_shipped_scenario_ci_runs(path, fmav_trim, tmp_path):
    s = load_scenario(path).ci_form()
    res = run_scenario(s, tmp_path / s.name, trim_result=fmav_trim)
    for f in ("states.csv", "loads.csv", "summary.json", "flight.png"):
        assert (tmp_path / s.name / f).stat().st_size > 0
    sm = json.loads((tmp_path / s.name / "summary.json").read_text())
    assert sm["name"] == s.name and sm["wingbeats"] == round(s.duration * 25)
    assert np.all(np.isfinite(res.states)) and res.states.shape[1] == 17
    assert sm["max_position_error_m"] < 0.1 and sm["max_tilt_rad"] < math.radians(30)
    assert len(sm["events"]) == len(s.events) + sum(e.kind == "kinematics" and e.wingbeats > 0 for e in s.events)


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
