"""Result directories: ``--force`` replaces only what dqhybrid wrote, unwritable outputs fail before any work,
folders follow the umask, and the manifest records a revision only for this project's checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dqhybrid.experiments.output import (
    OutputExistsError,
    OutputNotWritableError,
    atomic_output_dir,
    check_output_dir,
    is_dqhybrid_output,
    write_json,
)
from dqhybrid.experiments.run import manifest


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "dqhybrid", *args], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def _one_line_error(proc: subprocess.CompletedProcess[str], command: str, pattern: str) -> None:
    import re

    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"dqhybrid {command}: error: ")
    assert re.search(pattern, lines[0]), lines[0]


def test_force_refuses_a_folder_dqhybrid_did_not_write(tmp_path):
    thesis = tmp_path / "thesis"
    thesis.mkdir()
    (thesis / "chapter1.tex").write_text("months of work")
    with pytest.raises(OutputExistsError, match="dqhybrid did not write it"):
        check_output_dir(thesis, force=True)
    with pytest.raises(OutputExistsError, match="dqhybrid did not write it"):
        with atomic_output_dir(thesis, force=True):
            raise AssertionError("must not be entered")
    assert (thesis / "chapter1.tex").read_text() == "months of work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]  # no .tmp-/.old- folders left


def test_force_replaces_an_empty_folder_and_dqhybrid_output(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with atomic_output_dir(empty, force=True) as tmp:
        write_json(tmp / "manifest.json", manifest({}, 0))
    assert is_dqhybrid_output(empty)
    with atomic_output_dir(empty, force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in empty.iterdir()) == ["new.txt"]
    # a manifest that is not ours does not count
    other = tmp_path / "other"
    other.mkdir()
    (other / "manifest.json").write_text(json.dumps({"producer": "someone else"}))
    assert not is_dqhybrid_output(other)
    (other / "manifest.json").write_text("not json")
    assert not is_dqhybrid_output(other)
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep.json").write_text(json.dumps({"digest": "abc"}))
    assert is_dqhybrid_output(sweep)


def test_force_refuses_the_current_directory(tmp_path, monkeypatch):
    here = tmp_path / "work"
    here.mkdir()
    write_json(here / "manifest.json", manifest({}, 0))  # even a dqhybrid folder: it is where we stand
    monkeypatch.chdir(here)
    for out in (".", str(here), ".."):
        with pytest.raises(OutputExistsError, match="current directory"):
            check_output_dir(out, force=True)


@pytest.mark.parametrize(
    "where, pattern",
    [
        ("/proc/dqhybrid-out", r"cannot write in '/proc'"),
        ("/sys/dqhybrid-out", r"cannot write in '/sys'"),
        ("FILE/out", r"is not a directory"),
    ],
)
def test_unwritable_output_is_refused_before_any_work(tmp_path, where, pattern):
    (tmp_path / "FILE").write_text("a file")
    where = where.replace("FILE", str(tmp_path / "FILE"))
    if where.startswith("/sys") and not Path("/sys").exists():
        pytest.skip("no /sys here")
    with pytest.raises(OutputNotWritableError, match=pattern):
        check_output_dir(where)


def test_output_folder_follows_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_output_dir(tmp_path / "a") as tmp:
            (tmp / "f").write_text("x")
        assert (tmp_path / "a").stat().st_mode & 0o777 == 0o755
        os.umask(0o077)
        with atomic_output_dir(tmp_path / "b"):
            pass
        assert (tmp_path / "b").stat().st_mode & 0o777 == 0o700
    finally:
        os.umask(old)


def test_manifest_records_version_and_revision_only_of_this_checkout(tmp_path, monkeypatch):
    import dqhybrid
    from dqhybrid.experiments import run as R

    m = manifest({}, 1)
    assert m["producer"] == "dqhybrid" and m["version"] == dqhybrid.__version__
    src_root = Path(R.__file__).resolve().parents[3]
    if (src_root / ".git").exists():
        assert m["git_revision"] is not None and isinstance(m["git_dirty"], bool)
    # an installed copy inside some other repository: no revision, not that repository's HEAD
    other = tmp_path / "other_repo"
    fake = other / "lib" / "dqhybrid" / "experiments"
    fake.mkdir(parents=True)
    subprocess.run(["git", "init", "-q", str(other)], check=True)
    subprocess.run(
        [
            "git",
            "-C",
            str(other),
            "-c",
            "user.email=a@b",
            "-c",
            "user.name=a",
            "commit",
            "-q",
            "--allow-empty",
            "-m",
            "x",
        ],
        check=True,
    )
    monkeypatch.setattr(R, "__file__", str(fake / "run.py"))
    assert R._git_revision() == {"git_revision": None, "git_dirty": None}


def test_cli_force_thesis_cwd_and_proc_are_one_line_errors(tmp_path):
    thesis = tmp_path / "thesis"
    thesis.mkdir()
    (thesis / "chapter1.tex").write_text("months of work")
    _one_line_error(
        _cli("run", "exp1_hybrid", "--out", "thesis", "--force", "--no-figures", cwd=tmp_path),
        "run",
        "dqhybrid did not write it",
    )
    _one_line_error(
        _cli("run", "exp1_hybrid", "--out", ".", "--force", "--no-figures", cwd=thesis), "run", "current directory"
    )
    _one_line_error(
        _cli("reproduce", "--out", "/proc/x", "--quick", "--only", "exp1", cwd=tmp_path),
        "reproduce",
        "cannot write in '/proc'",
    )
    _one_line_error(
        _cli("run", "exp1_hybrid", "--out", "thesis/chapter1.tex/x", cwd=tmp_path), "run", "is not a directory"
    )
    assert (thesis / "chapter1.tex").read_text() == "months of work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]
