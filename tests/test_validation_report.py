"""``fmav validate all``: the report is produced, and its numbers are the check functions' numbers (the
functions the validation tests assert), with no second copy of a reference value."""

import json
import math
import re
from pathlib import Path

import pytest

from fmav_mujoco.validation import checks
from fmav_mujoco.validation.report import format_value

TESTS = Path(__file__).parent


def _md_rows(text: str) -> dict[str, list[str]]:
    """{check name: cells} of the report's Markdown tables (escaped pipes restored)."""
    rows = {}
    for line in text.splitlines():
        m = re.match(r"^\| `([^`]+)` \| (.*) \|$", line)
        if m:
            cells = [c.replace("\\|", "|") for c in re.split(r"(?<!\\) \| ", m.group(2))]
            rows[m.group(1)] = cells
    return rows


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    from fmav_mujoco.cli import main

    out = tmp_path_factory.mktemp("report")
    assert main(["validate", "all", "--quick", "--out-dir", str(out)]) == 0
    return out


def test_the_quick_report_is_written(quick_report):
    out = quick_report
    md = (out / "validation_report.md").read_text()
    html = (out / "validation_report.html").read_text()
    data = json.loads((out / "validation_report.json").read_text())
    assert data["quick"] is True and data["total"] == len(data["checks"])
    quick = [c.name for c in checks.CHECKS.values() if c.quick]
    assert [c["name"] for c in data["checks"]] == quick and len(quick) > 40
    assert set(_md_rows(md)) == set(quick)
    for fig in data["figures"]:
        assert (out / fig).stat().st_size > 0 and f"]({fig})" in md
    assert len(data["figures"]) >= 5 and html.count("data:image/png;base64,") == len(data["figures"])
    assert "## Failing checks" in md or data["passed"] == data["total"]


def _finite(v):
    """The JSON report's value for v: strict JSON, so a non-finite number is null."""
    return None if v is None or not math.isfinite(v) else v


def test_the_report_table_holds_the_check_functions_values(quick_report):
    """Every row equals a fresh call of its check function: measured, reference, tolerance, pass/fail."""
    data = json.loads((quick_report / "validation_report.json").read_text())
    rows = _md_rows((quick_report / "validation_report.md").read_text())
    for entry in data["checks"]:
        r = checks.CHECKS[entry["name"]].func()
        ref = [_finite(v) for v in r.reference] if isinstance(r.reference, tuple) else _finite(r.reference)
        assert (entry["measured"], entry["reference"], entry["tolerance"], entry["passed"]) == \
            (_finite(r.measured), ref, _finite(r.tolerance), r.passed), entry["name"]
        cells = rows[r.name]
        assert cells[1:5] == [format_value(r.measured), format_value(r.reference), format_value(r.tolerance),
                              r.criterion], r.name
        assert cells[6] == ("PASS" if r.passed else "**FAIL**")
    # the report lists its failing checks in a section of their own exactly when there are any
    failing = {e["name"] for e in data["checks"] if not e["passed"]}
    md = (quick_report / "validation_report.md").read_text()
    assert ("## Failing checks" in md) == bool(failing)
    if failing:
        listed = md.split("## Failing checks")[1].split("\n## ")[0]
        assert {name for name in failing if f"**{name}**" in listed} == failing


def test_every_check_is_asserted_by_a_test():
    """Each registered check's function is called from the test suite (so the report's rows are test numbers)."""
    source = "\n".join(p.read_text() for p in TESTS.glob("test_*.py") if p.name != Path(__file__).name)
    for name, c in checks.CHECKS.items():
        fn = getattr(c.func, "func", c.func).__name__
        fn = {"_trim_check": "trim_checks"}.get(fn, fn)
        assert f"checks.{fn}(" in source, f"no test calls checks.{fn} ({name})"


def test_no_reference_value_is_copied_into_the_checks():
    """The published and closed-form numbers live in references.py only."""
    text = Path(checks.__file__).read_text()
    for value in ("1.80", "1.70", "3.4727", "3.6816", "4.1373", "1.875104", "0.165", "0.0455", "13.5", "11 / 120"):
        assert value not in text, value


def test_unknown_check_names_are_rejected():
    with pytest.raises(ValueError, match="unknown check"):
        checks.run_checks(["section.colour"])


def test_a_failing_check_is_listed_and_marked_in_the_markdown():
    """The report's failing-checks section and FAIL cell, on a made-up result (no registered quick check
    fails at the moment, so the quick report alone does not exercise this branch)."""
    from fmav_mujoco.validation.report import _markdown

    good = checks.CheckResult("section.good", "a passing case", 1.0, 1.0, 0.01, "-", True, "src", "|m/r - 1| <= tol")
    bad = checks.CheckResult("section.bad", "a failing case", 2.0, 1.0, 0.01, "-", False, "src", "|m/r - 1| <= tol")
    md = _markdown([good, bad], [], 1.0, True, ["section"])
    listed = md.split("## Failing checks")[1].split("\n## ")[0]
    assert "**section.bad**" in listed and "**section.good**" not in listed
    rows = _md_rows(md)
    assert rows["section.bad"][6] == "**FAIL**" and rows["section.good"][6] == "PASS"
    assert "## Failing checks" not in _markdown([good], [], 1.0, True, ["section"])
