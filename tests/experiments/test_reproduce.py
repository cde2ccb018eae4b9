"""`dqhybrid reproduce --quick` end to end: report structure and verdicts that follow from the numbers."""

import json
import math
import operator
import subprocess
import sys

import pytest

from dqhybrid.cli.main import main

OPS = {">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt, "==": operator.eq}
EXPECTED_CLAIMS = {"C1a", "C1b", "C1c", "C1d", "C1e", "C2a", "C2b", "C3a", "C3b", "C4a", "C4b", "C5a", "C5b",
                   "C6a", "C6b", "CT"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "out"
    assert main(["reproduce", "--quick", "--quiet", "--out", str(out)]) == 0
    return out, json.loads((out / "report.json").read_text())


def _holds(rule, measured):
    # independent re-implementation of the rule semantics
    for c in rule:
        a = measured.get(c["left"])
        b = measured.get(c["right"]) if isinstance(c["right"], str) else c["right"]
        if a is None or b is None or (isinstance(a, float) and math.isnan(a)):
            return False
        if not OPS[c["op"]](a, b):
            return False
    return True


def test_report_structure(quick):
    out, doc = quick
    assert set(doc) >= {"claims", "settings"}
    ids = {c["id"] for c in doc["claims"]}
    assert ids == EXPECTED_CLAIMS
    for c in doc["claims"]:
        assert set(c) >= {"id", "experiment", "statement", "reading", "measured", "holds"}
        assert c["holds"] in (True, False)  # every component is present in this build
        assert c["rule"], c["id"]
        assert c["reading"] in (None, "variance", "std")
    # both noise readings and every sensitivity period appear for the Monte Carlo claims
    c1a = [c for c in doc["claims"] if c["id"] == "C1a"]
    assert {c["reading"] for c in c1a} == {"variance", "std"}
    assert {c["period"] for c in c1a} == set(doc["settings"]["paper"]["periods"]) | {doc["settings"]["paper"]["period"]}
    assert doc["settings"]["status"] == {n: "ok" for n in ("exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "trap")}


def test_every_verdict_follows_from_its_numbers(quick):
    _, doc = quick
    for c in doc["claims"]:
        assert c["holds"] == _holds(c["rule"], c["measured"]), c["id"]
    for v in doc["verdicts"]:
        main_entries = [c for c in doc["claims"] if c["id"] == v["id"] and c["main"]]
        held = {c["reading"] for c in main_entries if c["holds"]}
        readings = {c["reading"] for c in main_entries}
        if held == readings:
            expected = "holds"
        elif held:
            expected = "holds only under the " + " / ".join(f"{r} reading" for r in sorted(held))
        else:
            expected = "does not hold"
        assert v["verdict"] == expected, v["id"]


def test_deterministic_claims_hold(quick):
    _, doc = quick
    verdict = {v["id"]: v["verdict"] for v in doc["verdicts"]}
    # noise-free experiments: unwinding for large delta, none for small; the manipulator holds its pose
    for cid in ("C4a", "C4b", "C5a", "C5b", "CT"):
        assert verdict[cid] == "holds", cid


def test_report_files(quick):
    out, doc = quick
    md = (out / "report.md").read_text()
    assert "## Ambiguities" in md and md.count("**Noise level.**") == 1
    for title in ("Time step / sampling", "Rounded initial states", "Axis of #6", "Figure 4 counts",
                  "singular terms"):
        assert title in md
    assert "Projection of the rounded initial states" in md and "0.0973" in md
    for v in doc["verdicts"]:
        assert v["verdict"] in md
    figs = {p.name for p in (out / "figures").iterdir()}
    for i in range(1, 10):
        assert any(f.startswith(f"fig{i}_") and f.endswith(".png") for f in figs), i
    assert "fig_trap.png" in figs
    assert "](figures/fig1_discontinuous_noise.png)" in md
    man = json.loads((out / "manifest.json").read_text())
    assert "versions" in man and "platform" in man
    assert (out / "experiments" / "exp1.json").exists()


def test_existing_out_without_force_exits_2(quick, capsys):
    out, _ = quick
    before = (out / "report.json").stat().st_mtime_ns
    assert main(["reproduce", "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists; pass --force" in err[0]
    assert (out / "report.json").stat().st_mtime_ns == before


def test_bad_only_and_subprocess_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "dqhybrid", "reproduce", "--only", "exp9", "--out",
                           str(tmp_path / "o")], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        "dqhybrid reproduce: error: --only 'exp9': expected one of "
        "['exp1', 'exp2', 'exp3', 'exp4', 'exp5', 'exp6', 'trap']"]
    assert not (tmp_path / "o").exists()


def test_only_runs_one_experiment(tmp_path):
    out = tmp_path / "o"
    assert main(["reproduce", "--quick", "--quiet", "--only", "exp4", "--out", str(out)]) == 0
    doc = json.loads((out / "report.json").read_text())
    assert {c["experiment"] for c in doc["claims"]} == {"exp4"}
