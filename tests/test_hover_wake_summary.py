"""The summary of every shipped merge rule on the 20-cycle 2-D hover (fmav_mujoco.validation.hover_wake_summary),
against hand computations on synthetic member files and against the ensemble check on the shipped ones."""

import json
import math

import numpy as np
import pytest

from fmav_mujoco import cli
from fmav_mujoco.validation import checks
from fmav_mujoco.validation import hover_wake_ensemble as hwe
from fmav_mujoco.validation import hover_wake_summary as hws

CHECK = hwe.merge_settings()
#: the records of the earlier rule name no hard_rule ("oldest")
OLDEST = {"gamma_max": 0.5, "hard": 600, "limit": 300, "near": 1.0}
LATER = hwe.merge_settings((("hard", 2000), ("limit", 2000)))


def _key(settings):
    return json.dumps(hws.normal_settings(settings), sort_keys=True)


def _run(cl: float, cd: float) -> list:
    return [cl, 3.0, cd, 900]


def _write(path, records):
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


@pytest.fixture
def synthetic(tmp_path):
    """Member files of one timing: the check's merge (k 0-5, k 5 diverged) and the earlier rule (k 0-3,
    managed runs only) in the base file, a variant (k 0-2 and 4, managed only) in its own file, and one
    record of another model fingerprint."""
    rng = np.random.default_rng(7)
    u = {k: (0.8 + 0.1 * rng.standard_normal(), 1.3 + 0.05 * rng.standard_normal()) for k in range(6)}
    m_check = {k: (u[k][0] * (1.02 + 0.03 * rng.standard_normal()), u[k][1] * 0.99) for k in range(5)}
    m_old = {k: (u[k][0] * 1.05, u[k][1] * 1.04) for k in range(4)}
    m_later = {k: (u[k][0] * (0.97 + 0.02 * rng.standard_normal()), u[k][1]) for k in (0, 1, 2, 4)}
    base = [{"k": k, "model": "m", "settings": CHECK, "managed": _run(*m_check[k]) if k < 5 else None,
             "unmanaged": _run(*u[k])} for k in range(6)]
    base += [{"k": k, "model": "m", "settings": OLDEST, "managed": _run(*m_old[k])} for k in range(4)]
    base.append({"k": 9, "model": "elsewhere", "settings": CHECK, "managed": _run(1, 1), "unmanaged": _run(1, 1)})
    base.append({"k": 6, "model": "m", "settings": CHECK, "managed": _run(0.8, 1.3), "unmanaged": None})  # diverged
    base.append({"k": 7, "model": "m", "settings": CHECK, "managed": _run(0.8, 1.3)})  # no unmanaged run of k 7
    base.append({"k": 8, "model": "m", "managed": _run(0.8, 1.3)})  # no settings: not used
    lonely = hwe.merge_settings((("hard", 3000), ("limit", 3000)))
    base += [{"k": k, "model": "m", "settings": lonely, "managed": _run(0.8, 1.3)} for k in (10, 11)]
    _write(hwe.member_path(tmp_path, "symmetric", 20, 150), base)
    variant = [{"k": k, "model": "m", "merge": {"hard": 2000, "limit": 2000}, "settings": LATER,
                "managed": _run(*m_later[k])} for k in (0, 1, 2, 4)]
    _write(hwe.member_path(tmp_path, "symmetric", 20, 150, {"hard": 2000, "limit": 2000}), variant)
    return tmp_path, u, {"check": m_check, "oldest": m_old, "later": m_later}


def _by_rule(results):
    return {_key(r.settings): r for r in results}


def _expected(m: dict, u: dict, i: int) -> tuple[float, float]:
    """Change of the ratio of means over the shared k and its delta-method SE, written out by hand:
    var(R) = var(m_k - R u_k) / (n U^2)."""
    ks = sorted(m)
    mv, uv = np.array([m[k][i] for k in ks]), np.array([u[k][i] for k in ks])
    r = mv.mean() / uv.mean()
    return r - 1.0, math.sqrt(np.var(mv - r * uv, ddof=1) / len(ks)) / uv.mean()


def test_each_rule_is_paired_with_the_unmanaged_runs_of_its_own_members(synthetic):
    folder, u, managed = synthetic
    results, skipped = hws.shipped_results(folder, ("symmetric",), model=lambda t: "m", core_model=lambda t: "c")
    assert skipped == 4  # another fingerprint, no settings, and the two runs of a rule with no unmanaged run
    rules = _by_rule(results)
    assert len(rules) == 3
    for name, settings, pairs in (("check", CHECK, 5), ("oldest", OLDEST, 4), ("later", LATER, 4)):
        r = rules[_key(settings)]
        assert r.pairs == pairs and r.is_check == (name == "check")
        lift, lift_se = _expected(managed[name], u, 0)
        drag, drag_se = _expected(managed[name], u, 1)
        assert r.lift == pytest.approx(lift, rel=1e-12) and r.lift_se == pytest.approx(lift_se, rel=1e-9, abs=1e-8)
        assert r.drag == pytest.approx(drag, rel=1e-12, abs=1e-15)
        assert r.drag_se == pytest.approx(drag_se, rel=1e-9, abs=1e-8)  # sqrt of a rounding difference
        assert r.q == pytest.approx({5: 2.7764451, 4: 3.1824463}[pairs], rel=1e-6)  # Student's t, 0.975
    check = rules[_key(CHECK)]
    assert (check.diverged, check.managed_only) == (2, 1)  # k 5 (managed), k 6 (unmanaged); k 7
    # the earlier rule: +5 % lift and +4 % drag in every pair, so the interval is a point far outside 3 %
    old = rules[_key(OLDEST)]
    assert old.lift == pytest.approx(0.05) and old.drag == pytest.approx(0.04) and old.verdict == "fail"


def _force_delta(m: dict, u: dict) -> np.ndarray:
    """(F_managed - F_unmanaged) / |F_unmanaged| of the ensemble means, F = (drag, lift), by hand."""
    ks = sorted(m)
    f_m = np.array([[m[k][1], m[k][0]] for k in ks]).mean(axis=0)
    f_u = np.array([[u[k][1], u[k][0]] for k in ks]).mean(axis=0)
    return (f_m - f_u) / np.linalg.norm(f_u)


def test_the_mean_force_change_is_the_change_of_the_force_vector(synthetic):
    """delta, computed here, is the reported one, inside its 95 % range, and the verdict is that range
    against the 3 % bar; the earlier rule's +5 % lift and +4 % drag in every pair put the whole range
    above the bar: fail."""
    folder, u, managed = synthetic
    results, _ = hws.shipped_results(folder, ("symmetric",), model=lambda t: "m", core_model=lambda t: "c")
    rules = _by_rule(results)
    for name, settings in (("check", CHECK), ("oldest", OLDEST), ("later", LATER)):
        r = rules[_key(settings)]
        delta = _force_delta(managed[name], u)
        assert np.allclose(r.force_delta, delta, rtol=1e-12, atol=1e-15)
        assert r.force_nearest <= np.linalg.norm(delta) <= r.force_farthest
        expected = "pass" if r.force_farthest < 0.03 else "fail" if r.force_nearest > 0.03 else "undecided"
        assert r.force_verdict == expected
    old = rules[_key(OLDEST)]
    assert old.force_nearest > 0.03 and old.force_verdict == "fail"
    assert old.lift_verdict == old.drag_verdict == old.verdict == "fail"


def test_below_three_pairs_the_mean_force_is_not_judged(tmp_path):
    recs = [{"k": k, "model": "m", "settings": CHECK, "managed": _run(0.8, 1.3), "unmanaged": _run(0.7 + 0.1 * k, 1.3)}
            for k in range(2)]
    _write(hwe.member_path(tmp_path, "advanced", 20, 150), recs)
    (r,), _ = hws.shipped_results(tmp_path, ("advanced",), model=lambda t: "m", core_model=lambda t: "c")
    assert r.pairs == 2 and math.isnan(r.force_farthest) and r.force_verdict == "undecided"
    assert np.isfinite(r.force_delta).all()


def test_settings_that_differ_only_in_how_they_are_written_are_one_rule(tmp_path):
    """As the grouping sees them (JSON text of the normalised settings): 1 and 1.0, an implied "oldest"
    and the defaults named or not are one rule; records so written in one file form one group."""
    assert _key({**OLDEST, "gamma_max": 1}) == _key({**OLDEST, "gamma_max": 1.0, "hard_rule": "oldest"})
    assert _key({**OLDEST, "hard": 600.0}) == _key(OLDEST)
    assert _key(CHECK) == _key({**CHECK, "v0": 1e-3, "core_growth": False})
    assert _key(CHECK) != _key(OLDEST)
    recs = [{"k": k, "model": "m", "settings": {**OLDEST, "gamma_max": 1 if k % 2 else 1.0},
             "managed": _run(0.8, 1.3), "unmanaged": _run(0.7 + 0.05 * k, 1.3)} for k in range(4)]
    _write(hwe.member_path(tmp_path, "advanced", 20, 150), recs)
    (r,), _ = hws.shipped_results(tmp_path, ("advanced",), model=lambda t: "m", core_model=lambda t: "c")
    assert r.pairs == 4


def test_a_core_mismatch_drops_the_managed_run_but_not_the_unmanaged_one(tmp_path):
    """The unmanaged runs stored in core-growth records of another core fingerprint still pair with
    another rule's managed runs of the same k."""
    core = hwe.merge_settings((("core_growth", True), ("hard", 2000), ("limit", 2000)))
    recs = [{"k": k, "model": "m", "core_model": "old", "settings": core, "managed": _run(0.8, 1.3),
             "unmanaged": _run(0.7 + 0.05 * k, 1.3)} for k in range(4)]
    recs += [{"k": k, "model": "m", "settings": CHECK, "managed": _run(0.75, 1.3)} for k in range(4)]
    _write(hwe.member_path(tmp_path, "delayed", 20, 150), recs)
    (r,), skipped = hws.shipped_results(tmp_path, ("delayed",), model=lambda t: "m", core_model=lambda t: "new")
    assert r.is_check and r.pairs == 4 and skipped == 4


def test_a_core_growth_rule_needs_its_core_fingerprint(tmp_path):
    settings = hwe.merge_settings((("core_growth", True), ("hard", 2000), ("limit", 2000)))
    recs = [{"k": k, "model": "m", "core_model": "c1", "settings": settings, "managed": _run(0.8, 1.3),
             "unmanaged": _run(0.8 + 0.01 * k, 1.3)} for k in range(4)]
    _write(hwe.member_path(tmp_path, "delayed", 20, 150), recs)
    for core, found, skipped in (("c1", 1, 0), ("c2", 0, 4)):
        results, n_skipped = hws.shipped_results(tmp_path, ("delayed",), model=lambda t: "m",
                                                 core_model=lambda t, c=core: c)
        assert (len(results), n_skipped) == (found, skipped)


def test_rule_labels():
    assert hws.rule_label(CHECK) == "farthest above 1000, criterion from 300"
    assert hws.rule_label(OLDEST) == "oldest above 600, criterion from 300"
    assert hws.rule_label(LATER) == "farthest above 2000, criterion from 2000"  # the criterion acts above 2000
    same = hwe.merge_settings((("hard", 2000), ("hard_rule", "same_sign"), ("limit", 2000), ("v0", 0.0)))
    assert hws.rule_label(same) == "same-sign above 2000"
    assert hws.rule_label({**same, "core_growth": True, "near": 1.5, "gamma_max": 1.0}) == (
        "same-sign above 2000, cap 1, near 1.5 c, core growth")


def _result(**changes):
    base = dict(timing="delayed", settings=hws.normal_settings(CHECK), is_check=False, pairs=10, managed_only=0,
                diverged=0, lift=-0.05, lift_se=0.01, drag=0.001, drag_se=0.003, q=2.26, lift_verdict="fail",
                drag_verdict="pass", verdict="fail", force_delta=(0.001, -0.007), force_nearest=0.004,
                force_farthest=0.012, force_verdict="undecided")
    return hws.VariantResult(**{**base, **changes})


def test_each_panel_takes_its_own_verdicts_colour():
    assert hws.panel_colours(_result()) == (hws._COLOURS["fail"], hws._COLOURS["pass"], hws._COLOURS["undecided"])


def test_a_pipe_in_a_label_stays_inside_its_cell():
    r = _result(settings={**hws.normal_settings(CHECK), "hard_rule": "a|b"})
    row = hws.table_markdown([r]).splitlines()[2]
    assert "a\\|b" in row and row.replace("\\|", "").count("|") == 11


def test_table_and_figure(synthetic, tmp_path):
    folder, _, _ = synthetic
    results, _ = hws.shipped_results(folder, ("symmetric",), model=lambda t: "m", core_model=lambda t: "c")
    md = hws.table_markdown(results)
    rows = md.splitlines()
    assert len(rows) == 2 + len(results)
    assert {row.replace("\\|", "").count("|") for row in rows} == {11}  # 10 columns; escaped pipes are text
    assert "(the check's)" in md and "oldest above 600" in md
    png = hws.plot_summary(results, tmp_path / "s.png")
    assert png.stat().st_size > 10_000


def test_the_shipped_check_rule_agrees_with_the_ensemble_check():
    """Over the shipped files the summary's row for the check's merge is the ensemble check's numbers
    (advanced and symmetric: no stopping rule limits their look)."""
    results, _ = hws.shipped_results(timings=("advanced", "symmetric"))
    rows = {r.timing: r for r in results if r.is_check}
    if not rows:
        pytest.skip("no shipped ensemble member under this machine's model fingerprint")
    for timing, r in rows.items():
        s = checks.section_hover_wake_ensemble(timing).data["summary"]
        assert (r.pairs, r.verdict) == (s.pairs, s.verdict)
        assert (r.lift, r.lift_se, r.drag, r.drag_se) == pytest.approx(
            (s.change, s.standard_error, s.drag_change, s.drag_standard_error), rel=1e-12)
        fc = checks.section_hover_wake_mean_force(timing).data["force_change"]
        assert (r.force_nearest, r.force_farthest, r.force_verdict) == (fc.nearest, fc.farthest, fc.verdict)
        assert r.force_delta == pytest.approx(fc.delta, rel=1e-12)


def test_cli_writes_the_summary(tmp_path, capsys):
    if not hws.shipped_results(timings=("symmetric",))[0]:
        pytest.skip("no shipped ensemble member under this machine's model fingerprint")
    assert cli.main(["validate", "hover-wake-summary", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "hover_wake_summary.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    results, _ = hws.shipped_results()
    table = (tmp_path / "hover_wake_summary.md").read_text()
    assert "(the check's)" in out and table.count("\n| ") == len(results) + 1  # a row each, and the rule line
    assert cli.main(["validate", "hover-wake-summary", "--pairs", "3"]) == 2


def test_no_members_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="no shipped ensemble member"):
        hws.write_summary(tmp_path / "out", data_dir=tmp_path)
