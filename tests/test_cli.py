"""The CLI: a short demo writes its plot and a readable rerun recording; bad output paths fail first."""

import subprocess
import sys
import time

import numpy as np
import pytest
from rerun.chunk import RrdReader

from fmav_mujoco import cli


def test_short_demo_writes_plot_and_recording(tmp_path, capsys):
    rc = cli.main(["demo", "--duration", "0.4", "--out-dir", str(tmp_path), "--log-every", "2"])
    assert rc == 0
    out = capsys.readouterr().out
    for key in ("vehicle mass", "wingbeat frequency", "trim stroke_amplitude", "mean lift / weight",
                "position error RMS", "steps per wingbeat", "wall time", "wingbeats per wall-second"):
        assert key in out
    png = tmp_path / "hover.png"
    assert png.stat().st_size > 10_000
    rrd = tmp_path / "hover.rrd"
    store = RrdReader(str(rrd)).stream().collect()
    rows = {}
    for chunk in store.stream().to_chunks():
        rows[str(chunk.entity_path)] = rows.get(str(chunk.entity_path), 0) + chunk.num_rows
    for path in ("/world/body", "/world/body/wing_left", "/world/body/wing_right", "/world/forces/wing_left",
                 "/world/forces/total", "/plots/forces/lift_over_weight", "/plots/position/altitude",
                 "/world/body/wing_left/outline"):
        assert path in rows, sorted(rows)
    # 0.4 s at 200 us per step, every 2nd step, plus the initial sample
    assert rows["/world/body"] == 0.4 / 2e-4 / 2 + 1


def test_unwritable_output_fails_before_simulating(tmp_path, capsys):
    t0 = time.perf_counter()
    rc = cli.main(["demo", "--out-dir", str(tmp_path / "nope" / "deeper")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "output folder" in err and "does not exist" in err
    (tmp_path / "hover.rrd").mkdir()  # the recording's path is taken by a folder
    rc = cli.main(["demo", "--out-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "hover.rrd: it is a folder" in err
    assert time.perf_counter() - t0 < 5.0  # both failed before any trim or flight


def test_fmav_entry_point_help():
    out = subprocess.run([sys.executable, "-m", "fmav_mujoco.cli", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "demo" in out.stdout


def test_validate_section_writes_its_figures(tmp_path, capsys):
    assert cli.main(["validate", "section", "--out-dir", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["section_added_mass.png", "section_convergence.png", "section_delayed_stall.png",
                     "section_delayed_stall_resolved.png", "section_hover.png", "section_hover_mean_force.png",
                     "section_hover_wake_summary.png", "section_kelvin.png", "section_rotation.png",
                     "section_wagner.png", "section_wake_management.png"]
    assert "wagner: max |Phi - Jones|" in capsys.readouterr().out


def test_validate_beam_writes_its_figure(tmp_path, capsys):
    assert cli.main(["validate", "beam", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "beam_frequencies.png").stat().st_size > 10_000
    assert "beam n = 20" in capsys.readouterr().out


_SUITES = ["all", "section", "beam", "robofly", "sweep-rotation", "hover-wake-ensemble", "hover-step-convergence",
           "hover-start-convergence", "hover-wake-summary"]
_ENSEMBLES = ["hover-wake-ensemble", "hover-step-convergence"]
#: option -> (a value to give it, or None for a flag; the suites that read it, from cmd_validate's branches)
_READERS = {"--quick": (None, ["all"]), "--strict": (None, ["all", *_ENSEMBLES]),
            "--pairs": ("3", ["hover-wake-ensemble"]), "--managed": ("4", ["hover-wake-ensemble"]),
            "--members": ("3", ["hover-step-convergence"]),
            "--steps": ("150,300", ["hover-step-convergence", "hover-start-convergence"]),
            "--no-shipped-data": (None, _ENSEMBLES), "--workers": ("2", _ENSEMBLES),
            "--timing": ("delayed", _ENSEMBLES), "--cycles": ("2", _ENSEMBLES)}


def _argv(suite: str, option: str, value: str | None) -> list[str]:
    return ["validate", suite, option, *([] if value is None else [value])]


def test_every_validate_option_is_in_the_table():
    """Each option of `fmav validate` but the folder and the merge variant is in the CLI's table, with the
    suites that read it (so that no option can be silently ignored by a suite added later)."""
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices["validate"]
    options = {a.option_strings[0] for a in sub._actions if a.option_strings and a.dest != "help"}
    options -= {"--out-dir"} | {o for o in options if o.startswith("--merge-")}
    assert options == set(_READERS) == set(cli._VALIDATE_OPTIONS)
    for option, (_, readers) in _READERS.items():
        assert set(cli._VALIDATE_OPTIONS[option][0]) == set(readers), option


@pytest.mark.parametrize("option", sorted(_READERS))
def test_validate_options_are_refused_by_suites_that_ignore_them(option):
    """Every suite-specific option, given to each suite that would not read it, is refused with a message
    naming the option and its suites; given to a suite that reads it, it passes."""
    value, readers = _READERS[option]
    for suite in _SUITES:
        args = cli.build_parser().parse_args(_argv(suite, option, value))
        if suite in readers:
            cli._check_validate_options(args, {})
            continue
        with pytest.raises(ValueError, match=f"{option} applies to the .*{readers[-1]}.* only, not to '{suite}'"):
            cli._check_validate_options(args, {})


@pytest.mark.parametrize("option", ["--pairs", "--managed", "--members", "--workers", "--cycles"])
def test_a_zero_is_a_given_value(option):
    """0 == False in Python: a 0 given to a suite that ignores the option is refused all the same."""
    with pytest.raises(ValueError, match=option):
        cli._check_validate_options(cli.build_parser().parse_args(["validate", "beam", option, "0"]), {})


def test_a_refused_option_exits_with_status_2(tmp_path, capsys):
    assert cli.main(["validate", "beam", "--timing", "delayed", "--out-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--timing applies to the hover-wake-ensemble and hover-step-convergence suites only, not to 'beam'" in err
    assert not list(tmp_path.iterdir())


def test_validate_defaults_are_filled_in_for_the_suites_that_read_them():
    args = cli.build_parser().parse_args(["validate", "hover-wake-ensemble"])
    cli._check_validate_options(args, {})
    assert (args.pairs, args.workers, args.timing, args.cycles, args.members) == (70, 1, "advanced", 20, 50)
    args = cli.build_parser().parse_args(["validate", "hover-step-convergence", "--timing", "symmetric",
                                          "--cycles", "4"])
    cli._check_validate_options(args, {})
    assert (args.timing, args.cycles, args.workers, args.strict) == ("symmetric", 4, 1, False)


def test_inertia_vs_aero_experiment(tmp_path, capsys):
    from fmav_mujoco.experiments.inertia_vs_aero import progressive_rms

    # the progressive RMS of a sinusoid tends to amplitude / sqrt(2)
    t = np.linspace(1e-4, 50.0, 500001)
    assert progressive_rms(t, 3.0 * np.sin(2 * np.pi * t))[-1] == pytest.approx(3.0 / np.sqrt(2), rel=1e-3)
    assert cli.main(["experiment", "inertia-vs-aero", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "inertia_vs_aero.png").stat().st_size > 10_000
    assert "F1_rms/A_rms" in capsys.readouterr().out
