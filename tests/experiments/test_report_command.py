"""`dqhybrid report DIR`: re-renders report.md and report.html of a reproduce folder from its files, running
nothing, each file replaced whole; a DIR that is not such a folder is one line and exit 2."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from dqhybrid.cli.main import main
from dqhybrid.experiments import output, report


@pytest.fixture
def folder(quick_report, tmp_path):
    """A copy of the quick report's folder, free to re-render or break."""
    out, _ = quick_report
    dest = tmp_path / "copy"
    shutil.copytree(out, dest)
    return dest


def _snapshot(d):
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_report_re_renders_the_same_files_and_runs_nothing(folder, quick_report, monkeypatch, capsys):
    from dqhybrid.experiments import paper

    out, _ = quick_report

    def refuse(*a, **k):
        raise AssertionError("dqhybrid report ran an experiment")

    monkeypatch.setattr(paper, "run_all", refuse)
    monkeypatch.setattr(paper, "run_experiment", refuse)
    before = _snapshot(folder)
    (folder / "report.md").unlink()
    (folder / "report.html").unlink()
    assert main(["report", str(folder)]) == 0
    assert "report.md" in capsys.readouterr().out
    # what reproduce wrote, byte for byte; nothing else in the folder changed
    assert (folder / "report.md").read_bytes() == (out / "report.md").read_bytes()
    assert (folder / "report.html").read_bytes() == (out / "report.html").read_bytes()
    assert _snapshot(folder) == before
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no temporary file left


def test_report_subprocess(folder):
    md = (folder / "report.md").read_text(encoding="utf-8")
    (folder / "report.md").write_text("stale\n", encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "report", "--quiet", str(folder)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    assert (folder / "report.md").read_text(encoding="utf-8") == md


def test_a_failed_render_leaves_both_reports_as_they_were(folder, monkeypatch):
    before = _snapshot(folder)
    monkeypatch.setattr(report, "render_html", lambda data: (_ for _ in ()).throw(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        report.render_report(folder)
    assert _snapshot(folder) == before


def test_write_text_atomic_keeps_the_old_file_when_the_replace_fails(tmp_path, monkeypatch):
    p = tmp_path / "report.md"
    p.write_text("old", encoding="utf-8")
    output.write_text_atomic(p, "new ✓")
    assert p.read_text(encoding="utf-8") == "new ✓"
    mask = os.umask(0o022)
    os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~mask

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(output.os, "replace", fail)
    with pytest.raises(OSError, match="No space left"):
        output.write_text_atomic(p, "half")
    assert p.read_text(encoding="utf-8") == "new ✓"
    assert [q.name for q in tmp_path.iterdir()] == ["report.md"]


def test_a_folder_from_before_figures_were_recorded_keeps_its_figures(folder):
    doc = json.loads((folder / "report.json").read_text())
    del doc["figures"]
    (folder / "report.json").write_text(json.dumps(doc), encoding="utf-8")
    md = (folder / "report.md").read_text(encoding="utf-8")
    assert main(["report", "--quiet", str(folder)]) == 0
    new = (folder / "report.md").read_text(encoding="utf-8")
    images = [line for line in md.splitlines() if line.startswith("![")]
    assert images and [line for line in new.splitlines() if line.startswith("![")] == images
    assert 'src="figures/fig1_discontinuous_noise.png"' in (folder / "report.html").read_text(encoding="utf-8")


def _break(kind, folder, tmp_path):
    if kind == "missing":
        return tmp_path / "nope", "does not exist"
    if kind == "a file":
        f = tmp_path / "f.txt"
        f.write_text("x")
        return f, "is not a directory"
    if kind == "empty folder":
        (tmp_path / "empty").mkdir()
        return tmp_path / "empty", "report.json' is missing"
    if kind == "not json":
        (folder / "report.json").write_text("{not json", encoding="utf-8")
        return folder, "is not valid JSON"
    if kind == "not a report":
        (folder / "report.json").write_text('{"claims": 3}', encoding="utf-8")
        return folder, "is not a dqhybrid reproduce report"
    if kind == "experiment missing":
        (folder / "experiments" / "exp4.json").unlink()
        return folder, "exp4.json' is missing: report.json lists experiment 'exp4'"
    if kind == "a run folder":  # `dqhybrid run` writes a manifest but no report
        run = tmp_path / "run"
        run.mkdir()
        (run / "manifest.json").write_text('{"producer": "dqhybrid"}')
        return run, "report.json' is missing"
    raise AssertionError(kind)


@pytest.mark.parametrize(
    "kind", ["missing", "a file", "empty folder", "not json", "not a report", "experiment missing", "a run folder"]
)
def test_a_bad_dir_is_one_line_and_exit_2(kind, folder, tmp_path, capsys):
    path, message = _break(kind, folder, tmp_path)
    md = (folder / "report.md").read_bytes()
    assert main(["report", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("dqhybrid report: error: ") and message in err[0], err[0]
    assert "expected a folder written by dqhybrid reproduce --out" in err[0]
    assert (folder / "report.md").read_bytes() == md  # nothing rewritten


def test_a_bad_dir_through_a_subprocess(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "report", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "does not exist" in proc.stderr


def test_a_number_written_as_null_is_shown_as_nan_not_a_crash(folder):
    # to_jsonable writes NaN as null; an experiment's tables format numbers with f"{v:.3f}"
    e = json.loads((folder / "experiments" / "mst.json").read_text())
    key = next(iter(e["measured"]))
    cell = e["measured"][key]["hybrid"]
    cell["noise_free"]["torque_effort"] = None
    (folder / "experiments" / "mst.json").write_text(json.dumps(e), encoding="utf-8")
    assert main(["report", "--quiet", str(folder)]) == 0
    md = (folder / "report.md").read_text(encoding="utf-8")
    assert any(f"| {key.split('.')[1]} | hybrid |" in line and ", nan, " in line for line in md.splitlines())
