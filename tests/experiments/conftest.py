"""Fixtures shared by the report and reproduce tests: one `dqhybrid reproduce --quick --animations` folder per session.

Under pytest-xdist every test that uses it runs on one worker (tests/conftest.py groups them), so the
quick run is made once per test run, not once per worker.
"""

import json
import time

import pytest


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory):
    """``(folder, report.json)`` of a quick reproduction with the manipulator GIFs (about a minute).

    Tests must not change it: copy it first (``shutil.copytree``) to re-render or break it.
    """
    from dqhybrid.cli.main import main

    out = tmp_path_factory.mktemp("quick_report") / "out"
    t0 = time.perf_counter()
    assert main(["reproduce", "--quick", "--animations", "--quiet", "--out", str(out)]) == 0
    print(f"\nquick report with animations: {out} ({time.perf_counter() - t0:.1f} s)")
    return out, json.loads((out / "report.json").read_text(encoding="utf-8"))
