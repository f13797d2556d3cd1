"""The hover's first cycle at several steps: converged in the lagged regime, not at the wake ensemble's
150 steps per cycle; deterministic in the rotation phase; bad input refused; the CLI suite."""

import math

import numpy as np
import pytest

from fmav_mujoco import cli
from fmav_mujoco.validation import hover_start_convergence as hsc
from fmav_mujoco.validation.checks import _wang_hover


@pytest.fixture(scope="module")
def delayed():
    return hsc.run_timing("delayed", (150, 900, 1200))


def test_lagged_steps_converge_and_the_ensemble_step_does_not(delayed):
    """Between 900 and 1200 steps per cycle (both below the orbit lag) the first cycle's mean lift
    and drag agree to 0.005 in C_L and 1 %, its histories to 3 % RMS; the 150-step run (forward Euler)
    is off the 1200-step one by more than 5 times that in drag and by > 0.1 in C_L."""
    r = delayed
    assert r.lagged == {150: False, 900: True, 1200: True}
    assert abs(r.mean_lift[900] - r.mean_lift[1200]) < 0.005
    lagged_drag = abs(r.mean_drag[900] / r.mean_drag[1200] - 1.0)
    assert lagged_drag < 0.01
    assert r.rms_change(900, 1200, "lift") < 0.03 and r.rms_change(900, 1200, "drag") < 0.03
    assert abs(r.mean_drag[150] / r.mean_drag[1200] - 1.0) > 5 * lagged_drag
    assert r.mean_lift[150] - r.mean_lift[1200] > 0.1
    assert r.rms_change(150, 1200, "lift") > 0.15


def test_lagged_flag_is_the_orbit_lag_switch(delayed):
    """The hover's steps are lagged where u_max dt < tau = 0.01 c / u_max, i.e. above pi A0 / (0.01 c)
    = 879.6 steps per cycle (A0 = 2.8 c); the runs report the section's own flag."""
    from fmav_mujoco.aero.vortex2d import VortexSection

    switch = math.pi * 2.8 / 0.01
    for n in (750, 879, 880, 900, 1200):
        _, u_max, dt, _ = _wang_hover("delayed", n)
        assert VortexSection(1.0, dt, lev="kutta", u_ref=u_max).lagged == (n > switch), n
        assert not VortexSection(1.0, dt, lev="kutta", u_ref=u_max, scheme="rk2").lagged
    assert delayed.lagged == {150: False, 900: True, 1200: True}


def test_first_cycle_is_deterministic_in_the_phase(delayed):
    """A 1e-6 rad phase change, the step-convergence ensemble's ladder, moves the first cycle's mean
    lift by less than 0.005 (the ensemble's members scatter by ~0.01 in cycle 1, ~0.3 later)."""
    moved = hsc.run_timing("delayed", (150, 300), phase_offset=1e-6)
    assert abs(moved.mean_lift[150] - delayed.mean_lift[150]) < 0.005
    assert moved.mean_lift[150] != delayed.mean_lift[150]  # the offset reached the run
    again = hsc.run_timing("delayed", (150, 300))
    shift = again.mean_lift[300] - moved.mean_lift[300]
    assert shift != 0.0 and abs(shift) < 0.005


def test_rms_change_against_a_known_scaling():
    r = hsc.StartConvergence("delayed", (150, 300))
    base = np.sin(np.linspace(0.0, 2.0 * math.pi, hsc.BINS))
    r.lift_bins = {300: base, 150: 1.1 * base}
    r.drag_bins = {300: base + 2.0, 150: base + 2.0}
    assert r.rms_change(150, 300, "lift") == pytest.approx(0.1, rel=1e-12)
    assert r.rms_change(150, 300, "drag") == 0.0
    with pytest.raises(ValueError, match="what"):
        r.rms_change(150, 300, "moment")


@pytest.mark.parametrize("steps", [(150,), (150, 150), (100, 150), (150, 225), (150.5, 300), (0, 150),
                                   (150, math.nan), (150, math.inf), (150, "300")])
def test_bad_steps_are_refused(steps):
    with pytest.raises(ValueError, match="multiple of 150"):
        hsc.run_timing("delayed", steps)


def test_unknown_timing_is_refused(tmp_path):
    with pytest.raises(ValueError, match="timing"):
        hsc.run_timing("late", (150, 300))
    for timings in ((), ("delayed", "late")):  # refused before any run
        with pytest.raises(ValueError, match="timings"):
            hsc.run_start_convergence(tmp_path, timings=timings)


def test_cli_suite_prints_its_table_and_writes_the_figure(tmp_path, capsys):
    assert cli.main(["validate", "hover-start-convergence", "--steps", "150,300", "--out-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for timing in hsc.TIMINGS:
        assert f"{timing}, 150 vs 300 steps: RMS history change" in out and f"{timing}, 300 steps (Euler)" in out
    assert (tmp_path / "hover_start_convergence.png").stat().st_size > 20_000
    assert cli.main(["validate", "hover-start-convergence", "--steps", "100,150", "--out-dir", str(tmp_path)]) == 2
    assert "multiple of 150" in capsys.readouterr().err
