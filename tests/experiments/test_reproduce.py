"""`dqhybrid reproduce --quick` end to end: report structure and verdicts that follow from the numbers."""

import json
import math
import operator
import os
import shutil
import subprocess
import sys

import pytest

from dqhybrid.cli.main import main
from dqhybrid.experiments.paper import EXPERIMENTS

OPS = {">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt, "==": operator.eq}
EXPECTED_CLAIMS = {
    *(f"TQ{n}{x}" for n in (5, 6, 7, 8) for x in "ab"),
    "C1a",
    "C1b",
    "C1c",
    "C1d",
    "C1e",
    "C2a",
    "C2b",
    "C3a",
    "C3b",
    "C4a",
    "C4b",
    "C5a",
    "C5b",
    "C6a",
    "C6b",
    "CT",
    # beyond the paper: the dynamic level (dqhybrid.experiments.dynamics)
    "MST1",
    "MST2",
    "FT1",
    "FT2",
    "DM1",
    "DM2",
    # beyond the paper: tracking (dqhybrid.experiments.tracking)
    "TK1",
    "TK2",
    "TK3",
    "TC1",
    "TC2",
    "TW1",
}


@pytest.fixture
def quick(quick_report):
    """The session's ``reproduce --quick`` (conftest's ``quick_report``: the same run, with the GIFs as well).

    Its numbers, claims and figures are those of a quick run without ``--animations``: the flag only adds
    the manipulator GIFs to ``figures/``. One quick run serves the report and the reproduce tests.
    """
    return quick_report


def _cond(c, measured):
    if "any" in c:
        return any(_cond(d, measured) for d in c["any"])
    a = measured.get(c["left"])
    b = measured.get(c["right"]) if isinstance(c["right"], str) else c["right"]
    if a is None or b is None or (isinstance(a, float) and math.isnan(a)):
        return False
    return OPS[c["op"]](a, b)


def _holds(rule, measured):
    # independent re-implementation of the rule semantics
    return all(_cond(c, measured) for c in rule)


EXP5_READINGS = {"continuous law = DQ Robotics' pseudoinverse law", "continuous law = hybrid law with h frozen at 1"}


def test_report_structure(quick):
    out, doc = quick
    assert set(doc) >= {"claims", "settings"}
    ids = {c["id"] for c in doc["claims"]}
    assert ids == EXPECTED_CLAIMS
    for c in doc["claims"]:
        assert set(c) >= {"id", "experiment", "statement", "reading", "measured", "holds"}
        assert c["holds"] in (True, False)  # every component is present in this build
        assert c["rule"], c["id"]
        if c["id"].startswith("C5a"):
            assert c["reading"] in EXP5_READINGS or "(variant)" in c["reading"]
            assert c["main"] == ("(variant)" not in c["reading"])
        elif c["id"].startswith("MST"):  # the two published readings of MST's settings
            assert c["reading"] in ("crassidis", "hsl")
        elif c["id"].startswith("TK"):  # the tracking experiment's two gain readings
            from dqhybrid.experiments.tracking.kinematic import GAINS

            assert c["reading"] in GAINS
        elif c["id"].startswith("TQ") and c["id"] != "TQ5a" and c["id"] != "TQ5b":  # the two control structures
            assert c["reading"] in ("ct", "tsid")
        else:
            assert c["reading"] in (None, "variance", "std")
    assert {c["reading"] for c in doc["claims"] if c["id"] == "MST1"} == {"crassidis", "hsl"}
    # both noise readings and every sensitivity period appear for the Monte Carlo claims
    c1a = [c for c in doc["claims"] if c["id"] == "C1a"]
    assert {c["reading"] for c in c1a} == {"variance", "std"}
    assert {c["period"] for c in c1a} == set(doc["settings"]["paper"]["periods"]) | {doc["settings"]["paper"]["period"]}
    assert doc["settings"]["status"] == {
        n: "ok"
        for n in (
            "exp1",
            "exp2",
            "exp3",
            "exp4",
            "exp5",
            "exp6",
            "trap",
            "mst",
            "spacecraft",
            "dyn_robustness",
            "tracking",
            "chaser",
            "comau_waypoints",
            "torque_hold",
            "torque_chatter",
            "torque_flip",
            "torque_disturbance",
        )
    }
    md = (out / "report.md").read_text(encoding="utf-8")
    assert md.index("## Experiments") < md.index("## Beyond the paper: dynamics") < md.index("## Ambiguities")
    assert md.index("## Beyond the paper: tracking") < md.index("## Beyond the paper: torque-level manipulator")
    assert "| tsid.hybrid_offset | 0.01 |" in md  # the torque-level hold's table
    assert "| continuous | -q0 |" in md  # the spacecraft's table: rotation, torque, force, settling time


def test_every_verdict_follows_from_its_numbers(quick):
    _, doc = quick
    for c in doc["claims"]:
        assert c["holds"] == _holds(c["rule"], c["measured"]), c["id"]
    for v in doc["verdicts"]:
        entries = [c for c in doc["claims"] if c["id"] == v["id"]]
        main_entries = [c for c in entries if c["main"]]
        held = [c["reading"] for c in main_entries if c["holds"]]
        others = [c for c in entries if not c["main"] and c["holds"]]
        if len(held) == len(main_entries):
            assert v["verdict"] == "holds", v["id"]
        elif held:
            assert v["verdict"].startswith("holds only under the "), v["id"]
            for r in held:
                assert f"{r} reading" in v["verdict"], v["id"]
        elif others:
            assert v["verdict"].startswith("holds only "), v["id"]
            for c in others:  # every held period (or reading) is named
                assert (f"{c['period']:g}" if c["period"] is not None else c["reading"]) in v["verdict"], v["id"]
        else:
            assert v["verdict"] == "does not hold", v["id"]
        # the "holds under" column lists every entry
        n = sum(len(ps) for ps in v["holds_by_reading_and_period"].values())
        assert n == len(entries), v["id"]


def test_deterministic_claims_hold(quick):
    _, doc = quick
    verdict = {v["id"]: v["verdict"] for v in doc["verdicts"]}
    # noise-free experiments: unwinding for large delta, none for small; the manipulator holds its pose
    for cid in ("C4a", "C4b", "C5b", "CT"):
        assert verdict[cid] == "holds", cid
    # x_d = -x_m exactly: the pseudoinverse law unwinds, the h = 1 law sits on its (unstable) equilibrium
    assert verdict["C5a"] == "holds only under the continuous law = DQ Robotics' pseudoinverse law reading"


def test_exp5_exact_antipode(quick):
    out, doc = quick
    exp5 = json.loads((out / "experiments" / "exp5.json").read_text())["measured"]
    for law in ("discontinuous", "hybrid", "continuous"):  # not a single bit of motion
        m = exp5[law]
        assert m["initial_eta"] == pytest.approx(-1.0, abs=1e-12)
        assert max(m["ee_rotation_travelled"], m["ee_translation_travelled"], m["max_joint_excursion"]) <= 1e-9
    pinv = exp5["pseudoinverse"]
    assert pinv["initial_eta"] == pytest.approx(-1.0, abs=1e-12)
    assert 2 * math.pi - 0.3 <= pinv["ee_rotation_travelled"] <= 3 * math.pi and pinv["final_eta"] > 0.99
    off = exp5["continuous_offset"]  # the variant: the h = 1 law's equilibrium is unstable
    assert off["ee_rotation_travelled"] >= 2 * math.pi - 0.3 and off["final_eta"] > 0.99
    for law in ("discontinuous_offset", "hybrid_offset"):  # the others move by the 0.01 rad offset only
        assert exp5[law]["ee_rotation_travelled"] == pytest.approx(0.01, abs=1e-3)


def test_delay_is_measured_against_the_law_itself(quick):
    _, doc = quick
    for c in doc["claims"]:
        if c["id"] not in ("C1c", "C6b"):
            continue
        m = c["measured"]
        for law in ("discontinuous", "hybrid"):
            assert m[f"{law}.delay"] == pytest.approx(
                m[f"{law}.convergence_median_or_horizon"] - m[f"{law}.noise_free_convergence"]
            )
            assert m[f"{law}.delay_ci95_half"] >= 0
        # the cross-law difference is reported but is not part of the rule
        assert "cross_law.discontinuous_minus_hybrid_median" in m
        assert "cross_law" not in json.dumps(c["rule"])
        assert {"left": "discontinuous.delay", "op": ">", "right": "discontinuous.delay_ci95_half"} in c["rule"]


def test_report_files(quick):
    out, doc = quick
    md = (out / "report.md").read_text()
    assert "## Ambiguities" in md and md.count("**Noise level.**") == 1
    for title in (
        "Time step / sampling",
        "Rounded initial states",
        "Axis of #6",
        "Figure 4 counts",
        "singular terms",
        "Convergence lag / delay",
        "x_d = -x_m exactly",
    ):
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


def _shown(value, statement):
    """A rule's threshold as the statement prints it: 0.95 as "95%", 1e-9 as "1e-9", 2 pi - 0.3 as written."""
    from dqhybrid.experiments.core.criteria import number, percent

    forms = {f"{value:g}", number(value), percent(value), f"2 pi - {2 * math.pi - value:.10g}"}
    return any(f in statement for f in forms)


def test_every_threshold_of_a_rule_is_printed_in_its_statement(quick):
    _, doc = quick
    checked = 0
    for c in doc["claims"]:
        conds = [d for cond in c["rule"] for d in cond.get("any", [cond])]
        for d in conds:
            if isinstance(d["right"], str) or d["right"] == 0.0:  # a name, or "some switches occur"
                continue
            assert _shown(d["right"], c["statement"]), (c["id"], d, c["statement"])
            checked += 1
    assert checked > 50
    from dqhybrid.experiments.paper import CALM_MAX_SWITCHES, CHATTER_MIN_SWITCHES

    rules = doc["settings"]["rules"]
    assert str(CHATTER_MIN_SWITCHES) in rules["chattering"] and str(CALM_MAX_SWITCHES) in rules["no_chattering"]


def test_existing_out_without_force_exits_2(quick, capsys):
    out, _ = quick
    before = (out / "report.json").stat().st_mtime_ns
    assert main(["reproduce", "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists; pass --force" in err[0]
    assert (out / "report.json").stat().st_mtime_ns == before


def test_bad_only_and_subprocess_one_line(tmp_path):
    SHIPPED = [n for n, e in EXPERIMENTS.items() if type(e).__module__.startswith("dqhybrid.")]  # not the tests' toys
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "reproduce", "--only", "exp9", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [f"dqhybrid reproduce: error: --only 'exp9': expected one of {SHIPPED}"]
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def only_exp4(tmp_path_factory):
    """``(folder, finished process)`` of ``dqhybrid reproduce --quick --only exp4`` run as a user's shell runs it
    (80 columns): one run for the ``--only`` and the printed-summary tests."""
    out = tmp_path_factory.mktemp("only_exp4") / "o"
    env = {**os.environ, "COLUMNS": "80", "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "dqhybrid", "reproduce", "--quick", "--only", "exp4", "--out", str(out)]
    return out, subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)


def test_only_runs_one_experiment(only_exp4):
    out, proc = only_exp4
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "report.json").read_text())
    assert {c["experiment"] for c in doc["claims"]} == {"exp4"}


def test_quick_report_matches_the_golden_copy_number_for_number(quick, tmp_path):
    """Every number of the quick report equals the copy saved before the one-closed-loop redesign."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks/golden/compare.py"
    spec = importlib.util.spec_from_file_location("golden_compare", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    differ = mod.machine_differences()
    if differ:
        pytest.skip(f"golden copy written on another machine or library version: {differ}")
    out, doc = quick
    # the session's quick run has --animations: its figure lists name the GIFs (and MP4s) as well, which
    # the golden copy (a run without) lacks; the copy compared is that run's, without them
    plain = tmp_path / "plain"
    shutil.copytree(out / "experiments", plain / "experiments")
    animated = {
        name: [f for f in figs if f["file"].endswith((".gif", ".mp4"))] for name, figs in doc["figures"].items()
    }
    assert any(animated.values())
    figures = {name: [f for f in figs if f not in animated[name]] for name, figs in doc["figures"].items()}
    (plain / "report.json").write_text(json.dumps({**doc, "figures": figures}), encoding="utf-8")
    numbers, _texts = mod.compare(plain, path.parent / "quick")
    assert numbers == []


def test_the_printed_claim_summary_fits_the_terminal_and_cuts_at_words(only_exp4):
    out, proc = only_exp4
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "report.json").read_text())
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("  ")]
    assert len(lines) == len(doc["verdicts"]) >= 1
    for line, v in zip(lines, doc["verdicts"]):
        assert len(line) <= 80, line
        shown = line[len(f"  {v['id']:<4} {v['verdict']:<36} ") :].removesuffix(" …").split()
        words = " ".join(str(v["statement"]).split()).split()
        assert shown == words[: len(shown)], (shown, words)  # whole words only, never "Spe" or "w"


def test_only_help_comes_from_the_catalog_and_is_built_only_when_shown():
    """Parsing a command line imports no experiment; ``--help`` lists every registered one by section."""
    import subprocess
    import sys

    from dqhybrid.experiments.core import CATALOG

    code = (
        "import sys; from dqhybrid.cli.main import build_parser; "
        "build_parser().parse_args(['reproduce', '--quick', '--out', 'x']); "
        "print(sorted(m for m in sys.modules if m.startswith('dqhybrid.experiments.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    loaded = eval(out.stdout)  # noqa: S307 - a list of module names printed by the line above
    assert not [m for m in loaded if m.split(".")[2] in CATALOG.load().sections], loaded
    shown = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "reproduce", "--help"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout
    text = " ".join(shown.split())
    for key, names in CATALOG.groups(EXPERIMENTS).items():
        assert f"{CATALOG.sections[key].name}: {', '.join(names)}" in text, key
