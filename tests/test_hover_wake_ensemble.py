"""The ensemble job behind the 20-cycle hover wake-management question (issue 3): statistics, verdict,
resumption, parallel members, CLI."""

import json
import math
import re

import numpy as np
import pytest

from fmav_mujoco import cli
from fmav_mujoco.validation import checks
from fmav_mujoco.validation import hover_wake_ensemble as hwe


def _member(k, managed, unmanaged, peak_m=5.0, peak_u=6.0, cd_m=1.0, cd_u=1.0):
    return {"k": k, "managed": None if managed is None else [managed, peak_m, cd_m, 400],
            "unmanaged": None if unmanaged is None else [unmanaged, peak_u, cd_u, 6000], "wall_s": 1.0}


@pytest.mark.parametrize("change, se, expected", [
    (0.0, 0.01, "pass"),          # interval +-1.96 % inside +-3 %
    (0.01, 0.0095, "pass"),       # 1 +- 1.86 %
    (0.02, 0.01, "undecided"),    # 0.04 % .. 3.96 %
    (0.0, 0.02, "undecided"),     # the standard error alone is too large to decide
    (0.05, 0.005, "fail"),        # 4.02 % .. 5.98 %
    (-0.06, 0.01, "fail"),
    (math.nan, 0.01, "undecided"),
    (0.0, math.inf, "undecided"),
])
def test_verdict_compares_the_95_percent_interval_with_the_bar(change, se, expected):
    assert hwe.verdict(change, se) == expected


def test_verdict_with_few_degrees_of_freedom_uses_students_t():
    """0 +- 1.4 % passes on a normal quantile (+-2.74 %) but not at 4 degrees of freedom (t = 2.776:
    +-3.89 %); at 1000 the t quantile is the normal one to 0.2 %."""
    assert hwe.verdict(0.0, 0.014) == "pass" and hwe.verdict(0.0, 0.014, dof=4) == "undecided"
    assert hwe.quantile95(4) == pytest.approx(2.7764451, rel=1e-6)
    assert hwe.quantile95(1000) == pytest.approx(hwe.Z95, rel=2e-3) and hwe.quantile95(math.inf) == hwe.Z95
    assert math.isnan(hwe.quantile95(0.5)) and hwe.verdict(0.0, 0.001, dof=math.nan) == "undecided"


def test_summary_statistics_follow_from_the_members():
    rng = np.random.default_rng(7)
    m = 0.73 + 0.04 * rng.standard_normal(30)
    u = 0.73 + 0.05 * rng.standard_normal(30)
    members = [_member(k, a, b, peak_m=7.0 if k % 3 == 0 else 5.0) for k, (a, b) in enumerate(zip(m, u))]
    members += [_member(30, None, 0.7), _member(31, 0.7, None)]  # diverged runs are left out
    s = hwe.summarise(members[::-1])  # order does not matter
    assert s.pairs == 30 and s.diverged == [30, 31]
    np.testing.assert_array_equal(s.managed, m)
    assert s.change == pytest.approx(m.mean() / u.mean() - 1.0, rel=1e-12)
    # with both arms over the same members the delta method is the SE of the mean of the paired
    # relative differences m/M - u/U, times the ratio
    r = m.mean() / u.mean()
    se = r * np.std(m / m.mean() - u / u.mean(), ddof=1) / math.sqrt(30)
    assert s.standard_error == pytest.approx(se, rel=1e-12)
    assert s.peak_managed_above == 10
    assert s.drag_change == pytest.approx(0.0, abs=1e-15) and s.drag_standard_error == 0.0
    assert s.dof == 29 and s.verdict == hwe.verdict(s.change, s.standard_error, dof=29)


def test_managed_runs_alone_stay_out_of_the_change():
    """Members beyond the pairs carry a managed run only: they are counted, but the change, its error
    and the arm means are those of the complete pairs."""
    rng = np.random.default_rng(11)
    m = 0.75 + 0.05 * rng.standard_normal(80)
    u = 0.77 + 0.06 * rng.standard_normal(20)
    members = [_member(k, m[k], u[k]) for k in range(20)]
    members += [{"k": k, "managed": [m[k], 5.0, 1.0, 400]} for k in range(20, 80)]
    members += [{"k": k, "unmanaged": [0.5, 5.0, 1.0, 400]} for k in range(100, 105)]
    s = hwe.summarise(members)
    pairs_only = hwe.summarise(members[:20])
    assert (s.pairs, s.managed_only, s.n_managed, s.n_unmanaged) == (20, 60, 80, 25)
    assert s.change == pairs_only.change == pytest.approx(m[:20].mean() / u.mean() - 1.0, rel=1e-12)
    assert s.standard_error == pairs_only.standard_error and s.dof == pairs_only.dof == 19
    assert s.mean_managed == pytest.approx(m[:20].mean()) and s.mean_unmanaged == pytest.approx(u.mean())


def test_a_ladder_of_members_with_a_trend_in_k_biases_unequal_arms_but_not_the_pairs():
    """Why the managed runs alone stay out: members whose lift drifts with k (as neighbouring rotation
    phases share long-lived wake features), managed runs for k < 300, unmanaged for k < 40, no true
    change. Over all managed runs the change is about +5 % (the later members' higher lift), over the
    pairs it is within its error of zero."""
    rng = np.random.default_rng(23)
    k = np.arange(300)
    drift = 0.8 * (1.0 + 0.1 * k / 300)
    m = drift + 0.04 * rng.standard_normal(300)
    u = drift[:40] + 0.04 * rng.standard_normal(40)
    members = [_member(j, m[j], u[j]) for j in range(40)] + [{"k": j, "managed": [m[j], 5.0, 1.0, 400]}
                                                              for j in range(40, 300)]
    s = hwe.summarise(members)
    unequal = m.mean() / u.mean() - 1.0
    assert unequal > 0.04
    assert abs(s.change) < 3 * s.standard_error and s.change == pytest.approx(m[:40].mean() / u.mean() - 1.0)


@pytest.mark.parametrize("n_m, n_u, rho", [(40, 40, 0.0), (40, 40, 0.6), (160, 40, 0.6), (120, 30, -0.4),
                                           (5, 5, 0.0), (6, 6, 0.6), (200, 6, 0.0)])
def test_the_95_percent_interval_covers_the_true_change(n_m, n_u, rho):
    """Monte Carlo: ensembles drawn with a known change (-2 %) and pair correlation rho, some with
    managed runs alone beyond the n_u pairs, a few pairs too; the interval change +- q SE (q: the t
    quantile of the summary's degrees of freedom) must hold the truth in 95 % of them (binomial 3 SD
    over 1500 draws: +-1.7 %). With 5-6 pairs the normal quantile's interval holds it in under 92 %."""
    rng = np.random.default_rng(3)
    true_m, true_u, sd = 0.735, 0.75, 0.065
    hits = z_hits = 0
    draws = 1500
    for _ in range(draws):
        z1, z2 = rng.standard_normal((2, n_m))
        m = true_m + sd * z1
        u = true_u + sd * (rho * z1[:n_u] + math.sqrt(1 - rho**2) * z2[:n_u])
        members = [_member(k, m[k], u[k]) for k in range(n_u)] + [{"k": k, "managed": [m[k], 1.0, 1.0, 1]}
                                                                 for k in range(n_u, n_m)]
        s = hwe.summarise(members)
        err = abs(s.change - (true_m / true_u - 1.0))
        hits += err < hwe.quantile95(s.dof) * s.standard_error
        z_hits += err < hwe.Z95 * s.standard_error
    assert abs(hits / draws - 0.95) < 0.017, hits / draws
    if n_u <= 6:
        assert z_hits / draws < 0.92, z_hits / draws


def _sample(rng, n, mean, sd):
    """n values with exactly this sample mean and SD (ddof 1)."""
    x = rng.standard_normal(n)
    return mean + sd * (x - x.mean()) / x.std(ddof=1)


@pytest.mark.parametrize("change, expected, n0", [(0.015, "pass", 8), (0.05, "fail", 8), (-0.045, "fail", 8),
                                                  (0.015, "pass", 3), (0.0, "pass", 2)])
def test_the_pairs_to_decide_are_the_number_at_which_the_verdict_flips(change, expected, n0):
    """The planning estimate: pairs of the estimated number with the same change and spread decide
    the verdict (the way the change points), a few pairs fewer do not. Unmanaged runs all 0.9, so
    the error is the managed spread's: (1 + change) sd_rel / sqrt(n), with sd_rel = 0.05 / M; the
    estimate solves t(n - 1) (1 + change) sd_rel / sqrt(n) = |bar - |change|| (here by brentq)."""
    from scipy.optimize import brentq
    from scipy.stats import t

    rng = np.random.default_rng(3)

    def pairs(n):
        m_arm = _sample(rng, n, 0.9 * (1 + change), 0.05)
        return [_member(k, v, 0.9) for k, v in enumerate(m_arm)]

    s = hwe.summarise(pairs(n0))
    assert s.verdict == "undecided" and s.change == pytest.approx(change, rel=1e-9)
    n = s.pairs_to_decide
    sd_rel = 0.05 / (0.9 * (1 + change))
    margin = abs(0.03 - abs(change))
    solved = brentq(lambda x: t.ppf(0.975, x - 1) * (1 + change) * sd_rel / math.sqrt(x) - margin, 2.0, 1e5)
    assert n == pytest.approx(solved, rel=1e-6)
    assert hwe.summarise(pairs(math.ceil(n))).verdict == expected
    assert hwe.summarise(pairs(math.floor(n))).verdict == "undecided"
    text = hwe.to_decide_text(s)
    assert f"about {math.ceil(n)} complete pairs in all ({math.ceil(n) - n0} more)" in text


def test_the_pairs_to_decide_when_no_number_would_do():
    on_bar = hwe.summarise([_member(k, v, 0.9) for k, v in enumerate(_sample(np.random.default_rng(5), 6,
                                                                             0.9 * 1.03, 0.05))])
    assert on_bar.verdict == "undecided" and math.isinf(on_bar.pairs_to_decide)
    assert hwe.to_decide_text(on_bar).startswith("no number")
    assert math.isnan(hwe.summarise([_member(0, 0.9, 0.9), {"k": 1, "managed": [0.9, 5.0, 1.0, 400]}]).pairs_to_decide)
    decided = hwe.summarise([_member(k, 0.9, 0.9 + 0.001 * (k % 3)) for k in range(30)])
    assert decided.verdict == "pass" and decided.pairs_to_decide == 0.0


def _cycled(k, arm, lift_cycles):
    return {"k": k, arm: [float(np.mean(lift_cycles[1:])), 5.0, 1.0, 400],
            arm + "_cycles": {"lift": list(map(float, lift_cycles)), "drag": [1.0] * len(lift_cycles)}}


def test_the_age_trend_recovers_a_bias_that_grows_with_the_wake():
    """Managed runs whose lift drifts 0.4 % per cycle against the unmanaged runs: the change over
    cycles 11-20 less that over 2-10 is the drift times the distance of the halves' mean cycles
    (15.5 - 6 = 9.5 cycles); its standard error agrees with a bootstrap over the runs."""
    rng = np.random.default_rng(17)
    cyc = np.arange(1, 21)
    base = 0.9
    # a pair's two runs share a shift from the earlier to the later half (and each run an offset of
    # its own): the four half-means correlate, and the growth's error needs their covariance
    swing = np.where(cyc > 10, 1.0, -1.0)
    shared = 0.03 * rng.standard_normal(400)
    m_runs = [base * (1 + 0.004 * (cyc - 6)) + e * swing + 0.03 * rng.standard_normal() + 0.05 * rng.standard_normal(20)
              for e in shared]
    u_runs = [base + e * swing + 0.03 * rng.standard_normal() + 0.05 * rng.standard_normal(20) for e in shared]
    members = [{**_cycled(k, "managed", a), **_cycled(k, "unmanaged", b)}
               for k, (a, b) in enumerate(zip(m_runs, u_runs))]
    members += [_cycled(1000 + k, "managed", v) for k, v in enumerate(m_runs[:50])]  # alone: not in the trend
    a = hwe.summarise(members).age
    assert (a.early, a.late, a.n_managed, a.n_unmanaged) == ((2, 10), (11, 20), 400, 400)
    assert a.growth == pytest.approx(0.004 * 9.5, abs=3 * a.standard_error)
    assert a.change_early == pytest.approx(0.0, abs=3 * a.standard_error)
    m, u = np.array(m_runs), np.array(u_runs)

    def growth(mi, ui):
        mm, uu = m[mi], u[ui]
        return mm[:, 10:].mean() / uu[:, 10:].mean() - mm[:, 1:10].mean() / uu[:, 1:10].mean()

    assert growth(np.arange(400), np.arange(400)) == pytest.approx(a.growth, rel=1e-12)
    boot = [growth(i, i) for i in (rng.integers(0, 400, 400) for _ in range(1000))]  # pairs resampled whole
    assert a.standard_error == pytest.approx(np.std(boot), rel=0.1)
    # the same delta method with the arms taken as independent misses the pairs' covariance (the
    # shared swing cancels in the growth but not in either arm's own variance)
    x = np.column_stack([m[:, 1:10].mean(1), m[:, 10:].mean(1), u[:, 1:10].mean(1), u[:, 10:].mean(1)])
    me, ml, ue, ul = x.mean(axis=0)
    g = np.array([-1.0 / ue, 1.0 / ul, me / ue**2, -ml / ul**2])
    cov = np.cov(x.T) / 400
    cov[:2, 2:] = cov[2:, :2] = 0.0
    assert math.sqrt(g @ cov @ g) > 1.3 * np.std(boot)


def test_the_age_trend_needs_per_cycle_means_in_both_arms():
    a = hwe.summarise([_member(k, 0.9, 0.9) for k in range(5)]).age  # records without per-cycle means
    assert math.isnan(a.growth) and math.isinf(a.standard_error) and (a.n_managed, a.n_unmanaged) == (0, 0)


def test_a_drag_change_fails_the_verdict_even_if_lift_passes():
    members = [_member(k, 0.73 + 0.001 * (k % 3), 0.73 + 0.001 * (k % 2), cd_m=1.2 + 0.001 * k, cd_u=1.0 + 0.001 * k)
               for k in range(20)]
    s = hwe.summarise(members)
    assert hwe.verdict(s.change, s.standard_error, dof=s.dof) == "pass"
    assert s.drag_change == pytest.approx(0.2, rel=0.02) and s.verdict == "fail"


@pytest.mark.parametrize("rho", [0.0, 0.6])
def test_batch_means_see_correlated_neighbours(rho):
    """Paired differences along k as an AR(1) sequence: independent (rho 0), the batch-means error
    agrees with the pairs' SE; correlated (rho 0.6), it exceeds it by about sqrt((1 + rho) / (1 - rho))
    = 2 (the long-run variance of AR(1)), which the pairs' SE does not see. 1000 pairs, blocks of 25."""
    rng = np.random.default_rng(4)
    n = 1000
    e = np.empty(n)
    e[0] = rng.standard_normal()
    for i in range(1, n):
        e[i] = rho * e[i - 1] + math.sqrt(1 - rho**2) * rng.standard_normal()
    u = 0.8 + 0.03 * rng.standard_normal(n)
    m = u * (1 + 0.05 * e)
    mm, uu = dict(enumerate(m)), dict(enumerate(u))
    _, se, _, _ = hwe._ratio_and_error(mm, uu)
    ratio = hwe.batch_means_error(mm, uu, block=25) / se
    expected = math.sqrt((1 + rho) / (1 - rho))
    assert ratio == pytest.approx(expected, rel=0.3), ratio
    assert math.isnan(hwe.batch_means_error(dict(list(mm.items())[:15]), uu, block=10))


def test_the_eta_prices_each_job_by_its_kind():
    """Two unmanaged jobs (~180 s) and ten managed ones (~9 s) left on two workers: (2 x 180 + 10 x 9) / 2;
    a kind not yet seen is priced from the other by the cost ratio; never sooner than the dearest job."""
    walls = {True: [170.0, 190.0], False: [8.0, 10.0]}
    assert hwe._eta([True] * 2 + [False] * 10, walls, 2) == pytest.approx((360 + 90) / 2)
    assert hwe._eta([False] * 4, {True: [200.0], False: []}, 1) == pytest.approx(4 * 200.0 / hwe.UNMANAGED_COST_RATIO)
    assert hwe._eta([True], {True: [], False: [5.0]}, 1) == pytest.approx(5.0 * hwe.UNMANAGED_COST_RATIO)
    assert hwe._eta([], walls, 2) == 0.0 and math.isnan(hwe._eta([True], {True: [], False: []}, 2))
    assert hwe._eta([True], walls, 4) == pytest.approx(180.0)  # one job left uses one worker
    assert hwe._eta([True] + [False] * 4, walls, 4) == pytest.approx(180.0)  # the dearest job bounds it


def test_running_change_ends_at_the_summary():
    members = [_member(k, 0.7 + 0.01 * k, 0.72) for k in range(6)]
    n, ch, se, half = hwe.running_change(members)
    s = hwe.summarise(members)
    assert n.tolist() == [2, 3, 4, 5, 6]
    assert ch[-1] == pytest.approx(s.change) and se[-1] == pytest.approx(s.standard_error)
    assert half[-1] == pytest.approx(hwe.quantile95(s.dof) * s.standard_error)
    assert ch[0] == pytest.approx(0.705 / 0.72 - 1.0)


def test_the_ensemble_resumes_and_its_first_member_is_the_plain_pair(tmp_path):
    """Two 3-cycle members, the second in a resumed call: member 0 is the plain managed / unmanaged
    run of the check, member 1 has its rotation phase moved by 1e-9 rad; a torn line from an
    interrupted write is ignored."""
    said = []
    s1, (path, fig) = hwe.run_ensemble(tmp_path, n_pairs=2, cycles=3, progress=said.append)
    assert s1.pairs == 2 and fig.exists() and fig.stat().st_size > 10_000
    with path.open("a") as f:
        f.write('{"k": 7, "managed": [0.1')  # torn
    said.clear()
    s2, _ = hwe.run_ensemble(tmp_path, n_pairs=3, cycles=3, progress=said.append)
    assert "2 members stored" in said[0] and "1 to run" in said[0]
    recs = hwe.load_members(path)
    assert sorted(r["k"] for r in recs) == [0, 1, 2] and s2.pairs == 3
    _, cl_m, _, _, _ = checks._hover_wake_run("advanced", True, 3)
    _, cl_f, _, _, _ = checks._hover_wake_run("advanced", False, 3)
    first = next(r for r in recs if r["k"] == 0)
    assert first["managed"][0] == pytest.approx(cl_m[150:].mean(), rel=1e-12)
    assert first["unmanaged"][0] == pytest.approx(cl_f[150:].mean(), rel=1e-12)
    assert first["managed"][1] == pytest.approx(np.abs(cl_m[150:]).max(), rel=1e-12)
    per_cycle = cl_m.reshape(3, 150).mean(axis=1)
    assert first["managed_cycles"]["lift"] == pytest.approx(per_cycle.tolist(), rel=1e-5)
    assert len(first["unmanaged_cycles"]["drag"]) == 3
    second = next(r for r in recs if r["k"] == 1)
    assert second["unmanaged"][0] != first["unmanaged"][0]
    # the in-process check function gives the same members
    e = checks.hover_wake_ensemble("advanced", 2, cycles=3)
    assert e["managed"].tolist() == [first["managed"][0], second["managed"][0]]
    assert e["change"] == pytest.approx(e["managed"].mean() / e["unmanaged"].mean() - 1.0)
    assert 0.0 <= e["standard_error"] < 1.0


def test_worker_processes_give_the_same_members_as_one_process(tmp_path):
    """Spawned single-threaded workers reproduce the in-process members to the last bit (short,
    coarse runs: 2 cycles of 40 steps)."""
    s, (path, _) = hwe.run_ensemble(tmp_path, n_pairs=2, cycles=2, steps_per_cycle=40, workers=2)
    pooled = {r["k"]: r for r in hwe.load_members(path)}
    for k in (0, 1):
        here = hwe.run_member("advanced", k, 2, 40)
        assert pooled[k]["managed"] == here["managed"] and pooled[k]["unmanaged"] == here["unmanaged"]


def test_cli_job_prints_the_verdict(tmp_path, capsys):
    rc = cli.main(["validate", "hover-wake-ensemble", "--pairs", "2", "--cycles", "2", "--out-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0 and "verdict" in out and "lift change of the ensemble mean" in out
    members = hwe.load_members(hwe.member_path(tmp_path, "advanced", 2, 150))
    assert len(members) == 2
    expected = 0 if hwe.summarise(members).verdict == "pass" else 1
    assert re.search(r"verdict \(95 % interval vs the 3 % bar\) +" + hwe.summarise(members).verdict + "\n", out)
    assert re.search(r"managed runs alone \(not in the change\) +0\n", out)
    assert cli.main(["validate", "hover-wake-ensemble", "--pairs", "2", "--cycles", "2", "--out-dir", str(tmp_path),
                     "--strict"]) == expected  # resumed: nothing to run


@pytest.mark.parametrize("kwargs", [{"timing": "early"}, {"n_pairs": 1}, {"cycles": 1}, {"workers": 0},
                                    {"steps_per_cycle": 4}, {"n_pairs": 2.5}])
def test_bad_ensemble_arguments_raise(tmp_path, kwargs):
    with pytest.raises(ValueError):
        hwe.run_ensemble(tmp_path, **kwargs)


def test_member_file_is_json_lines(tmp_path):
    path = hwe.member_path(tmp_path, "advanced", 20, 150)
    path.write_text(json.dumps(_member(0, 0.7, 0.71)) + "\n" + "not json\n" + json.dumps([1, 2]) + "\n")
    assert [r["k"] for r in hwe.load_members(path)] == [0]


def test_merge_variants_are_named_by_what_differs_from_the_check():
    assert hwe.merge_variant(None) == () and hwe.merge_variant(dict(checks.HOVER_WAKE_MERGE)) == ()
    assert hwe.merge_variant({"hard": 1200, "limit": 600.0}) == (("hard", 1200), ("limit", 600))
    assert hwe.member_path("d", "advanced", 20, 150, {"limit": 600, "hard": 1200}).name == \
        "hover_wake_ensemble_advanced_20cycles_150steps_merge-hard1200-limit600.jsonl"
    assert hwe.member_path("d", "advanced", 20, 150, {"limit": 300}).name == \
        "hover_wake_ensemble_advanced_20cycles_150steps.jsonl"
    # the earlier hard rule, as a variant of today's check
    assert hwe.member_path("d", "advanced", 20, 150, {"hard_rule": "oldest", "hard": 600}).name == \
        "hover_wake_ensemble_advanced_20cycles_150steps_merge-hard600-hard_ruleoldest.jsonl"


def test_the_criterion_tolerance_is_a_variant_only_where_it_differs_from_the_amalgamation_default():
    """v0 joined the variable settings after the stored records were written: the check's merge and
    a variant that leaves v0 at its default keep their settings (and so their stored records)."""
    from fmav_mujoco.aero.vortex2d import Amalgamation

    assert hwe.merge_variant({"v0": Amalgamation.v0}) == ()
    assert hwe.merge_settings() == dict(sorted(checks.HOVER_WAKE_MERGE.items()))
    v = hwe.merge_variant({"v0": 0, "hard_rule": "same_sign", "limit": 2000, "hard": 2000})
    assert v == (("hard", 2000), ("hard_rule", "same_sign"), ("limit", 2000), ("v0", 0.0))
    assert hwe.merge_settings(v) == {**checks.HOVER_WAKE_MERGE, "hard": 2000, "hard_rule": "same_sign",
                                     "limit": 2000, "v0": 0.0}
    assert hwe.member_path("d", "delayed", 20, 150, dict(v)).name == \
        "hover_wake_ensemble_delayed_20cycles_150steps_merge-hard2000-hard_rulesame_sign-limit2000-v00.0.jsonl"


def test_core_growth_is_a_variant_only_where_it_is_on():
    """core_growth joined the variable settings after the stored records: off, it leaves the check's
    merge (and every stored variant) as it was; on, it names its own file."""
    from fmav_mujoco.aero.vortex2d import Amalgamation

    assert hwe.merge_variant({"core_growth": Amalgamation.core_growth}) == ()
    v = hwe.merge_variant({"v0": 0, "hard_rule": "same_sign", "limit": 2000, "hard": 2000, "core_growth": True})
    assert v == (("core_growth", True), ("hard", 2000), ("hard_rule", "same_sign"), ("limit", 2000), ("v0", 0.0))
    assert hwe.merge_settings(v)["core_growth"] is True and "core_growth" not in hwe.merge_settings()
    assert hwe.member_path("d", "delayed", 20, 150, dict(v)).name == ("hover_wake_ensemble_delayed_20cycles_150steps"
                                                                       "_merge-core_growthTrue-hard2000-hard_rule"
                                                                       "same_sign-limit2000-v00.0.jsonl")


@pytest.mark.parametrize("merge", [{"window": 5}, {"limit": 0}, {"limit": 2.5}, {"hard": 100}, {"near": -1.0},
                                   {"near": math.nan}, {"gamma_max": 0.0}, {"gamma_max": math.nan},
                                   {"hard_rule": "youngest"}, {"gamma_max": "0.5"}, {"v0": -1e-3},
                                   {"v0": math.inf}, {"v0": "0"}, {"core_growth": 1}, {"core_growth": "yes"}])
def test_bad_merge_variants_raise(tmp_path, merge):
    with pytest.raises(ValueError):
        hwe.run_ensemble(tmp_path, n_pairs=2, cycles=2, steps_per_cycle=40, merge=merge)


def test_a_merge_variant_reuses_the_stored_unmanaged_runs_and_matches_a_full_run(tmp_path):
    """A variant run after the check's own: every member takes its unmanaged run from the stored file
    (bit-identical to running it), runs its managed one with the variant's merge (which merges here,
    where the check's does not reach its limit of 300 vortices), and its file and figure carry the
    variant's name."""
    _, (base, _) = hwe.run_ensemble(tmp_path, n_pairs=2, cycles=2, steps_per_cycle=40)
    variant = {"limit": 50, "hard": 100}
    said = []
    s, (path, fig) = hwe.run_ensemble(tmp_path, n_pairs=2, cycles=2, steps_per_cycle=40, merge=variant,
                                      progress=said.append)
    assert "2 to run" in said[0] and "2 of them re-using a stored unmanaged run" in said[0]
    assert path.name.endswith("_merge-hard100-limit50.jsonl") and fig.name == path.stem + ".png" and fig.exists()
    stored = {r["k"]: r for r in hwe.load_members(base)}
    for rec in hwe.load_members(path):
        full = hwe.run_member("advanced", rec["k"], 2, 40, merge=variant)
        assert rec["unmanaged_reused"] and "unmanaged_reused" not in full
        assert rec["unmanaged"] == stored[rec["k"]]["unmanaged"] == full["unmanaged"]
        assert rec["managed"] == full["managed"] and rec["merge"] == {"hard": 100, "limit": 50}
        assert rec["managed"][3] < stored[rec["k"]]["managed"][3]  # the variant merged, the check's did not
        assert rec["managed"][0] != stored[rec["k"]]["managed"][0]
    assert s.pairs == 2 and s.unmanaged.tolist() == [stored[k]["unmanaged"][0] for k in (0, 1)]


def test_cli_hard_rule_variant(tmp_path, capsys):
    """--merge-hard-rule: the earlier rule as a variant (its records name it), a rule that does not
    exist a clear error."""
    assert cli.main(["validate", "hover-wake-ensemble", "--pairs", "2", "--cycles", "2", "--out-dir", str(tmp_path),
                     "--merge-limit", "100", "--merge-hard", "140", "--merge-hard-rule", "oldest"]) == 0
    assert "merge hard 140, hard_rule oldest, limit 100" in capsys.readouterr().out
    variant = {"limit": 100, "hard": 140, "hard_rule": "oldest"}
    members = hwe.load_members(hwe.member_path(tmp_path, "advanced", 2, 150, variant))
    assert len(members) == 2 and all(r["settings"]["hard_rule"] == "oldest" and r["merge"] == variant for r in members)
    assert cli.main(["validate", "hover-wake-ensemble", "--pairs", "2", "--cycles", "2", "--out-dir", str(tmp_path),
                     "--merge-hard-rule", "youngest"]) == 2
    assert "hard_rule" in capsys.readouterr().err


def test_cli_merge_variant(tmp_path, capsys):
    assert cli.main(["validate", "hover-wake-ensemble", "--pairs", "2", "--cycles", "2", "--out-dir", str(tmp_path),
                     "--merge-limit", "100", "--merge-hard", "140"]) == 0
    out = capsys.readouterr().out
    assert "merge hard 140, limit 100" in out and "verdict" in out
    members = hwe.load_members(hwe.member_path(tmp_path, "advanced", 2, 150, {"limit": 100, "hard": 140}))
    assert len(members) == 2 and all(r["merge"] == {"hard": 140, "limit": 100} for r in members)


def test_cli_merge_variant_with_the_criterion_off_and_the_same_sign_rule(tmp_path, capsys):
    """--merge-v0 0 leaves every merge to the hard rule, which still merges (in two cycles most of the
    wake is within the chord of the stroke that is never merged, so the count is not yet at 100)."""
    assert cli.main(["validate", "hover-wake-ensemble", "--pairs", "2", "--cycles", "2", "--out-dir", str(tmp_path),
                     "--merge-limit", "100", "--merge-hard", "100", "--merge-v0", "0",
                     "--merge-hard-rule", "same_sign"]) == 0
    variant = {"hard": 100, "hard_rule": "same_sign", "limit": 100, "v0": 0.0}
    members = hwe.load_members(hwe.member_path(tmp_path, "advanced", 2, 150, variant))
    assert len(members) == 2 and all(r["merge"] == variant and r["settings"]["v0"] == 0.0 for r in members)
    assert all(r["managed"][3] < r["unmanaged"][3] - 50 for r in members)
    # the records carry the run's merge counters (member 0 run again here)
    from fmav_mujoco.aero import vortex_kernels as vk

    sec, *_ = checks._hover_wake_compute("advanced", True, 2, 150, 0.0, tuple(variant.items()))
    rec0 = next(r for r in members if r["k"] == 0)
    assert rec0["managed_merges"] == {"merged": int(sec.st[vk.S_MERGED] - sec.st[vk.S_CAPTURED]),
                                      "fallback": int(sec.st[vk.S_MERGE_FALLBACK])}
    assert rec0["managed_merges"]["merged"] > 50
    assert "verdict" in capsys.readouterr().out


def test_cli_merge_variant_with_core_growth(tmp_path, capsys):
    """--merge-core-growth runs the managed runs with growing cores: its members differ from the same
    variant's without it (the merges start within the two cycles) and say so in their settings."""
    args = ["validate", "hover-wake-ensemble", "--pairs", "2", "--cycles", "2", "--out-dir", str(tmp_path),
            "--merge-limit", "100", "--merge-hard", "100", "--merge-v0", "0", "--merge-hard-rule", "same_sign"]
    assert cli.main(args) == 0 and cli.main([*args, "--merge-core-growth"]) == 0
    variant = {"hard": 100, "hard_rule": "same_sign", "limit": 100, "v0": 0.0}
    plain = hwe.load_members(hwe.member_path(tmp_path, "advanced", 2, 150, variant))
    grown = hwe.load_members(hwe.member_path(tmp_path, "advanced", 2, 150, {**variant, "core_growth": True}))
    assert len(plain) == len(grown) == 2 and grown[0]["settings"]["core_growth"] is True
    assert grown[0]["managed"] != plain[0]["managed"]
    assert "verdict" in capsys.readouterr().out
    # its records carry the core probe's fingerprint and are ignored under another one
    path = hwe.member_path(tmp_path, "advanced", 2, 150, {**variant, "core_growth": True})
    assert all(r["core_model"] == hwe.core_fingerprint("advanced") for r in grown)
    stale = [{**r, "core_model": "0" * 12} for r in grown]
    path.write_text("".join(json.dumps(r) + "\n" for r in stale))
    found, ignored = hwe.stored_members(tmp_path, "advanced", 2, 150, {**variant, "core_growth": True})
    assert found == {} and ignored == 2


def test_the_core_probe_exercises_the_cores():
    """The probe run behind :func:`hover_wake_ensemble.core_fingerprint` merges, and its forces move
    with core growth (so the fingerprint changes with the cores' numerics)."""
    probe = hwe._PROBE_MERGE
    _, cl_plain, _, _, _ = checks._hover_wake_compute("advanced", True, 2, 40, 0.0, probe)
    _, cl_core, _, _, _ = checks._hover_wake_compute("advanced", True, 2, 40, 0.0, probe + (("core_growth", True),))
    assert np.abs(cl_core - cl_plain).max() > 1e-6


def test_reuse_comes_from_any_variant_of_the_same_setup_and_model_only(tmp_path):
    """Variant B re-uses the unmanaged runs that variant A stored (no base file), resumes without
    running anything, and ignores records of another model fingerprint and files of another setup
    whose names share a prefix with this one's."""
    a, b = {"limit": 50, "hard": 100}, {"limit": 60, "hard": 120}
    _, (path_a, _) = hwe.run_ensemble(tmp_path, n_pairs=2, cycles=2, steps_per_cycle=40, merge=a)
    recs_a = {r["k"]: r for r in hwe.load_members(path_a)}
    fp = hwe.model_fingerprint("advanced")
    assert all(r["model"] == fp for r in recs_a.values()) and len(fp) == 12
    # a file of another setup (400 steps per cycle) with a fake unmanaged result under this model
    other = hwe.member_path(tmp_path, "advanced", 2, 400)
    other.write_text(json.dumps({**_member(2, 0.5, 0.5), "model": fp}) + "\n")
    assert sorted(hwe.stored_unmanaged(tmp_path, "advanced", 2, 40)) == [0, 1]
    assert hwe.stored_unmanaged(tmp_path, "advanced", 2, 40, model="0" * 12) == {}
    said = []
    s, (path_b, _) = hwe.run_ensemble(tmp_path, n_pairs=3, cycles=2, steps_per_cycle=40, merge=b, progress=said.append)
    assert "3 to run" in said[0] and "2 of them re-using a stored unmanaged run" in said[0]
    recs_b = {r["k"]: r for r in hwe.load_members(path_b)}
    assert [recs_b[k]["unmanaged"] for k in (0, 1)] == [recs_a[k]["unmanaged"] for k in (0, 1)]
    assert "unmanaged_reused" not in recs_b[2] and s.pairs == 3
    said.clear()
    hwe.run_ensemble(tmp_path, n_pairs=3, cycles=2, steps_per_cycle=40, merge=b, progress=said.append)
    assert "3 members stored" in said[0] and "0 to run" in said[0]
    # a stored member of another model version is run again, not resumed
    lines = path_b.read_text().splitlines()
    path_b.write_text("\n".join(lines[:-1] + [json.dumps({**json.loads(lines[-1]), "model": "0" * 12})]) + "\n")
    said.clear()
    hwe.run_ensemble(tmp_path, n_pairs=3, cycles=2, steps_per_cycle=40, merge=b, progress=said.append)
    assert "1 stored member(s)" in said[0] and "ignored" in said[0] and "1 to run" in said[1]


@pytest.mark.parametrize("option", [["--merge-limit", "600"], ["--managed", "9"], ["--no-shipped-data"]])
def test_ensemble_options_belong_to_the_ensemble_suite(capsys, option):
    assert cli.main(["validate", "beam", *option]) == 2
    err = capsys.readouterr().err
    assert "hover-wake-ensemble" in err and "suite" in err and "only" in err and option[0].split("-")[2] in err


def test_managed_runs_alone_are_completed_into_pairs_later(tmp_path):
    """--managed beyond --pairs: the extra member runs its managed run alone; asking for it as a pair
    later runs only its unmanaged run, and the completed record equals a full member's."""
    s, (path, _) = hwe.run_ensemble(tmp_path, n_pairs=2, n_managed=3, cycles=2, steps_per_cycle=40)
    assert (s.pairs, s.managed_only) == (2, 1)
    alone = next(r for r in hwe.load_members(path) if r["k"] == 2)
    assert alone["managed"] and "unmanaged" not in alone
    said = []
    s, _ = hwe.run_ensemble(tmp_path, n_pairs=3, cycles=2, steps_per_cycle=40, progress=said.append)
    assert "1 to run" in said[0] and "1 unmanaged runs" in said[0] and (s.pairs, s.managed_only) == (3, 0)
    done = hwe.stored_members(tmp_path, "advanced", 2, 40, data_dirs=())[0][2]
    full = hwe.run_member("advanced", 2, 2, 40)
    assert done["managed"] == full["managed"] == alone["managed"] and done["unmanaged"] == full["unmanaged"]
    with pytest.raises(ValueError, match="n_managed"):
        hwe.run_ensemble(tmp_path, n_pairs=3, n_managed=2, cycles=2, steps_per_cycle=40)


def test_members_in_a_data_dir_are_resumed_and_new_ones_go_to_the_out_dir(tmp_path):
    data, out = tmp_path / "data", tmp_path / "out"
    _, (shipped, _) = hwe.run_ensemble(data, n_pairs=2, cycles=2, steps_per_cycle=40, data_dirs=())
    said = []
    s, (path, _) = hwe.run_ensemble(out, n_pairs=3, cycles=2, steps_per_cycle=40, data_dirs=(data,),
                                    progress=said.append)
    assert "2 members stored" in said[0] and "1 to run" in said[0] and s.pairs == 3
    assert [r["k"] for r in hwe.load_members(path)] == [2] and len(hwe.load_members(shipped)) == 2
    said.clear()
    hwe.run_ensemble(out, n_pairs=3, cycles=2, steps_per_cycle=40, data_dirs=(), progress=said.append)
    assert "2 to run" in said[0]  # without the data dir only k = 2 is stored


@pytest.mark.parametrize("timing", ["advanced", "symmetric", "delayed"])
def test_shipped_members_reproduce_on_this_machine(timing):
    """The members shipped in validation/ensemble_data are this model's: where the machine gives the
    same fingerprint, re-running the first and the last member's managed run gives the stored numbers
    to the last bit (the unmanaged runs, 2.5-5 min each, are covered by the fingerprint)."""
    members, _ = hwe.stored_members(hwe.DATA_DIR, timing, 20, 150, data_dirs=())
    if not members:
        pytest.skip(f"no shipped member under this machine's fingerprint {hwe.model_fingerprint(timing)}")
    with_managed = sorted(k for k, r in members.items() if r.get("managed"))
    for k in (with_managed[0], with_managed[-1]):
        here = hwe.run_member(timing, k, 20, 150, with_unmanaged=False)
        assert here["managed"] == members[k]["managed"], k


def test_a_record_is_resumed_only_under_the_merge_settings_it_ran_with(tmp_path):
    """Records carry all four merge settings: one whose settings are not the check's (say, written
    before the check's merge changed) is not taken for the check's merge."""
    fp = hwe.model_fingerprint("advanced")
    path = hwe.member_path(tmp_path, "advanced", 2, 40)
    good = {**_member(0, 0.7, 0.71), "model": fp, "settings": hwe.merge_settings()}
    stale = {**_member(1, 0.7, 0.71), "model": fp, "settings": {**hwe.merge_settings(), "gamma_max": 9.0}}
    path.write_text(json.dumps(good) + "\n" + json.dumps(stale) + "\n")
    members, other = hwe.stored_members(tmp_path, "advanced", 2, 40, data_dirs=())
    assert sorted(members) == [0] and other == 1
    assert hwe.run_member("advanced", 0, 2, 40, with_unmanaged=False)["settings"] == dict(
        sorted(checks.HOVER_WAKE_MERGE.items()))
