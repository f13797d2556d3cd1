"""The time-step convergence study of the 20-cycle hover (issue 3's wake-management bar beside the
model's own step error): estimator, verdicts, resumption, CLI."""

import json
import math

import numpy as np
import pytest

from fmav_mujoco import cli
from fmav_mujoco.validation import hover_step_convergence as hsc
from fmav_mujoco.validation import hover_wake_ensemble as hwe


def _run(steps, k, lift, drag=2.0, vortices=6000):
    return {"k": k, "steps_per_cycle": steps, "unmanaged": None if lift is None else [lift, 5.0, drag, vortices],
            "unmanaged_cycles": {"lift": [lift or 0.0] * 3, "drag": [drag] * 3}, "wall_s": 1.0}


def _runs(records):
    return {(r["steps_per_cycle"], r["k"]): r for r in records}


def test_a_scaled_arm_gives_its_scale_exactly():
    """Every 300-step run 10 % above the 150-step run of its member: the change is +10 % with a zero
    SE (the covariance over shared k enters), outside the bar; an identical arm is within it."""
    rng = np.random.default_rng(3)
    base = 0.28 + 0.07 * rng.standard_normal(40)
    recs = [_run(150, k, v) for k, v in enumerate(base)]
    recs += [_run(300, k, 1.1 * v, drag=2.0) for k, v in enumerate(base)]
    recs += [_run(75, k, v, drag=2.0) for k, v in enumerate(base)]
    s = hsc.summarise_study(_runs(recs), "delayed")
    assert s.members == 40 and s.diverged == 0
    by = {c.steps_per_cycle: c for c in s.changes}
    assert by[300].lift == pytest.approx(0.1, rel=1e-12) and by[300].lift_se < 1e-8
    assert by[300].lift_verdict == "outside the bar"
    assert by[75].lift == pytest.approx(0.0, abs=1e-12) and by[75].lift_verdict == "within the bar"
    assert by[300].drag_verdict == "within the bar"
    assert s.mean_lift[150] == pytest.approx(base.mean(), rel=1e-12)
    assert s.lift_se[150] == pytest.approx(base.std(ddof=1) / math.sqrt(40), rel=1e-12)


def test_the_mean_force_change_is_the_force_vector_change():
    """Each arm's mean force vector (drag, lift), computed here: the step change of the mean force is
    (F_arm - F_150) / |F_150|; with every run of the arm scaled by one factor in lift and drag its 95 %
    ellipse hugs |delta| = factor - 1, so 4 % fails the 3 % bar and 1 % passes; below 3 members, none."""
    rng = np.random.default_rng(5)
    lift = 0.28 + 0.07 * rng.standard_normal(30)
    drag = 1.95 + 0.1 * rng.standard_normal(30)
    recs = [_run(150, k, lift[k], drag[k]) for k in range(30)]
    recs += [_run(300, k, 1.04 * lift[k], 1.04 * drag[k]) for k in range(30)]
    recs += [_run(75, k, 1.01 * lift[k], 1.01 * drag[k]) for k in range(30)]
    by = {c.steps_per_cycle: c for c in hsc.summarise_study(_runs(recs), "delayed").changes}
    f150 = np.array([drag.mean(), lift.mean()])
    for steps, factor, verdict in ((300, 1.04, "fail"), (75, 1.01, "pass")):
        f = by[steps].force
        assert np.allclose(f.delta, (factor - 1.0) * f150 / np.linalg.norm(f150), rtol=1e-9, atol=1e-15)
        assert f.norm == pytest.approx(factor - 1.0, rel=1e-9)
        # the ratio is exact in every pair, only the direction of F scatters: a thin ellipse about |delta|
        assert f.nearest <= factor - 1.0 <= f.farthest < 1.001 * (factor - 1.0)
        assert f.verdict == verdict
    two = [r for r in recs if r["k"] < 2]
    assert all(c.force is None for c in hsc.summarise_study(_runs(two), "delayed").changes)


def test_only_members_complete_and_finite_in_every_arm_enter():
    recs = [_run(150, k, 0.3 + 0.01 * k) for k in range(7)] + [_run(300, k, 0.4 + 0.01 * k) for k in range(5)]
    recs += [_run(75, k, 0.2 + 0.01 * k) for k in range(7)]
    recs[1] = _run(150, 1, None)  # diverged: member 1 leaves every arm
    recs[2]["unmanaged"][2] = math.nan  # a stored value that is not finite: member 2 leaves too
    recs.append(_run(300, 6, None))  # diverged while its member's other arms are pending: counted
    s = hsc.summarise_study(_runs(recs), "delayed")
    assert s.members == 3 and s.diverged == 3  # members 0, 3, 4 (5 lacks its 300-step run)
    assert s.mean_lift[300] == pytest.approx(0.4 + 0.01 * (0 + 3 + 4) / 3, rel=1e-12)
    assert s.mean_lift[75] == pytest.approx(0.2 + 0.01 * 7 / 3, rel=1e-12) and s.max_vortices[300] == 6000
    assert all(math.isfinite(c.lift) and math.isfinite(c.drag) for c in s.changes)


def test_the_verdict_takes_students_t_at_members_minus_one():
    """Five members whose 300-step lift is 10 % above their 150-step lift, +- 7 % between members:
    the interval clears the 3 % bar on a normal quantile but not on t at 4 degrees of freedom."""
    base = np.array([0.25, 0.30, 0.27, 0.33, 0.29])
    ratio = 1.10 + np.array([0.0, 0.08, -0.08, 0.06, -0.06])
    recs = [_run(150, k, v) for k, v in enumerate(base)] + [_run(300, k, v) for k, v in enumerate(base * ratio)]
    c = hsc.summarise_study(_runs(recs), "delayed", steps=(150, 300)).changes[0]
    assert hwe.verdict(c.lift, c.lift_se) == "fail"  # outside the bar with 1.96
    assert c.lift - hwe.quantile95(4) * c.lift_se < 0.03 < c.lift - hwe.Z95 * c.lift_se
    assert c.lift_verdict == "undecided"


def test_the_interval_covers_the_true_ratio_of_independent_arms():
    """Independent normal arms (mean lift 0.28 and 0.35, scatter 25 %, 60 members): the 95 % interval
    of the change covers the true +25 % in 95 % of 2000 replications, within the binomial scatter (SD
    0.49 %; the delta method's bias at this n is far smaller)."""
    rng = np.random.default_rng(11)
    covered = 0
    reps = 2000
    for _ in range(reps):
        a = 0.28 * (1 + 0.25 * rng.standard_normal(60))
        b = 0.35 * (1 + 0.25 * rng.standard_normal(60))
        recs = [_run(150, k, v) for k, v in enumerate(a)] + [_run(300, k, v) for k, v in enumerate(b)]
        c = hsc.summarise_study(_runs(recs), "delayed", steps=(150, 300)).changes[0]
        q = hwe.quantile95(59)
        covered += abs(c.lift - 0.25) <= q * c.lift_se
    assert abs(covered / reps - 0.95) < 0.02


def test_bad_input_raises(tmp_path):
    for kwargs, text in (({"timing": "late"}, "timing"), ({"members": 1}, "members"), ({"cycles": 1}, "cycles"),
                         ({"workers": 0}, "workers"), ({"steps": (150,)}, "two step counts"),
                         ({"steps": (4, 150)}, "integer >= 8"), ({"steps": (75.5, 150)}, "integer >= 8"),
                         ({"steps": (75, 300)}, "reference")):
        with pytest.raises(ValueError, match=text):
            hsc.run_study(tmp_path, **kwargs)
    with pytest.raises(ValueError, match="reference"):
        hsc.summarise_study({}, "delayed", steps=(75, 300))


def test_a_study_runs_resumes_and_ignores_other_fingerprints(tmp_path):
    s, paths = hsc.run_study(tmp_path, "delayed", members=2, cycles=2, steps=(40, 150), data_dirs=())
    assert s.members == 2 and paths[1].exists()
    assert s.ensemble is not None and s.ensemble.runs == 0  # no wake-ensemble run stored for this setup
    lines = paths[0].read_text().splitlines()
    assert len(lines) == 4
    rec = json.loads(lines[0])
    assert rec["model"] == hwe.model_fingerprint("delayed")
    # a stored run is the run itself: run again directly, bit for bit
    again = hsc.run_one("delayed", rec["k"], 2, rec["steps_per_cycle"])
    assert again["unmanaged"] == rec["unmanaged"] and again["unmanaged_cycles"] == rec["unmanaged_cycles"]
    # a resumed study runs nothing; a record of another model is ignored and run again
    s2, _ = hsc.run_study(tmp_path, "delayed", members=2, cycles=2, steps=(40, 150), data_dirs=())
    assert len(paths[0].read_text().splitlines()) == 4 and s2.mean_lift == s.mean_lift
    assert rec["phase_offset"] == rec["k"] * hsc.PHASE_STEP
    # keep three good records, spoil the fourth's model and another's phase ladder, tear the last line:
    # the two spoiled runs are run again, the good ones are kept
    recs = [json.loads(line) for line in lines]
    recs[0]["model"] = "0" * 12
    recs[1]["phase_offset"] = recs[1]["k"] * 1e-9 if recs[1]["k"] else 1e-3
    paths[0].write_text("".join(json.dumps(r) + "\n" for r in recs) + '{"k": 1, "steps_')
    s3, _ = hsc.run_study(tmp_path, "delayed", members=2, cycles=2, steps=(40, 150), data_dirs=())
    new = [json.loads(line) for line in paths[0].read_text().splitlines()[5:]]
    assert sorted((r["steps_per_cycle"], r["k"]) for r in new) == sorted(
        (r["steps_per_cycle"], r["k"]) for r in recs[:2])
    assert s3.mean_lift == s.mean_lift  # the same runs, bit for bit


def test_records_without_a_phase_offset_count_as_the_first_ladder(tmp_path):
    model = hwe.model_fingerprint("delayed")
    path = hsc.study_path(tmp_path, "delayed", 2)
    recs = [dict(_run(150, k, 0.3), model=model) for k in range(3)]
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert len(hsc.load_runs(tmp_path, "delayed", 2, model, data_dirs=())) == 3


def test_the_reference_arm_against_the_wake_ensemble_is_unpaired(tmp_path):
    """The study's 150-step arm (members 0-3, lift 0.30 each) against stored wake-ensemble runs
    (members 0-5 of another ladder, lift 0.24 or 0.26): +20 %, and no k is taken for a pair."""
    model = hwe.model_fingerprint("delayed")
    ens = [{"k": k, "model": model, "managed": [0.2, 5.0, 2.0, 900],
            "unmanaged": [0.24 if k % 2 else 0.26, 5.0, 2.0, 6000]} for k in range(6)]
    hwe.member_path(tmp_path, "delayed", 2, 150).write_text("".join(json.dumps(r) + "\n" for r in ens))
    runs = _runs([_run(150, k, 0.30) for k in range(4)] + [_run(40, k, 0.31) for k in range(4)])
    s = hsc.summarise_study(runs, "delayed", steps=(40, 150))
    chk = hsc.against_wake_ensemble(runs, s, 2, tmp_path, model, data_dirs=())
    assert chk.runs == 6 and chk.lift == pytest.approx(0.2, rel=1e-12) and chk.drag == pytest.approx(0.0, abs=1e-12)
    # unpaired: the SE is the ensemble's own (the study arm has no scatter), sd / sqrt(6) / mean * ratio
    sd = np.std([0.26, 0.24] * 3, ddof=1)
    assert chk.lift_se == pytest.approx(1.2 * sd / math.sqrt(6) / 0.25, rel=1e-9)


def test_the_arms_differ_where_the_step_differs():
    """Two cycles of one member at 40 and 150 steps per cycle are different runs (the study is not
    comparing a run with itself), and the 40-step run sheds fewer vortices."""
    a, b = hsc.run_one("delayed", 0, 2, 40), hsc.run_one("delayed", 0, 2, 150)
    assert a["unmanaged"][0] != b["unmanaged"][0] and a["unmanaged"][3] < b["unmanaged"][3]


def test_cli_study_prints_the_changes(tmp_path, capsys):
    rc = cli.main(["validate", "hover-step-convergence", "--timing", "delayed", "--members", "2", "--cycles", "2",
                   "--steps", "40,150", "--out-dir", str(tmp_path), "--no-shipped-data"])
    out = capsys.readouterr().out
    assert rc == 0 and "40 against 150 steps: lift / drag change" in out and "members complete in every arm" in out
    assert cli.main(["validate", "hover-step-convergence", "--steps", "75;150", "--out-dir", str(tmp_path)]) == 2
    assert "--steps = '75;150': expected integers" in capsys.readouterr().err
    assert cli.main(["validate", "section", "--members", "3", "--out-dir", str(tmp_path)]) == 2
    assert "hover-step-convergence suite only" in capsys.readouterr().err


def test_cli_prints_the_mean_force_change_of_the_shipped_study(tmp_path, capsys):
    """Over the shipped delayed study (read, nothing run): a row per arm with the mean-force change and its
    ellipse, in the study's words for the verdict."""
    model = hwe.model_fingerprint("delayed")
    runs = hsc.load_runs(tmp_path, "delayed", 20, model)
    if len(hsc.complete_members(runs, hsc.DEFAULT_STEPS)[0]) < 3:
        pytest.skip("no shipped step-study runs under this machine's model fingerprint")
    assert cli.main(["validate", "hover-step-convergence", "--timing", "delayed", "--members", "2",
                     "--out-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if "mean force (drag, lift) change" in line]
    assert len(rows) == 2 and all("95 % ellipse" in r and "|delta|" in r for r in rows)
    assert any("(within the bar)" in r for r in rows) and not any("(pass)" in r for r in rows)


def test_shipped_study_runs_reproduce_on_this_machine():
    """The shipped study's runs are this model's: where the machine gives the same fingerprint,
    re-running the cheapest arm's first member (75 steps per cycle, about 15 s) gives the stored
    numbers to the last bit."""
    model = hwe.model_fingerprint("delayed")
    runs = hsc.load_runs(hwe.DATA_DIR, "delayed", 20, model, data_dirs=())
    cheap = sorted(k for (n, k) in runs if n == 75)
    if not cheap:
        pytest.skip(f"no shipped study run under this machine's fingerprint {model}")
    stored = runs[(75, cheap[0])]
    here = hsc.run_one("delayed", cheap[0], 20, 75)
    assert here["unmanaged"] == stored["unmanaged"] and here["unmanaged_cycles"] == stored["unmanaged_cycles"]
