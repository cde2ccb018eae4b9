"""Figures of runs that diverge or end early: drawn up to what is finite, the end marked, or skipped in one line."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import loads_scenario
from dqhybrid.plots.paper import RunFiguresWarning, drawable_samples, render_run

# the hybrid pose wrench law with a stiffness far too large for its period: the body's pose leaves the
# unit dual quaternions (k_p = 1e5: huge but finite values to the horizon) or overflows (k_p = 1e8)
DIVERGING = """
[scenario]
name = "diverging"
horizon = 10.0
seed = 1

[plant]
kind = "rigid_body_dynamics"
mass = 1.0
inertia = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
initial_pose = [0.3320, 0.4618, 0.1917, 0.7999, -1.4534, -0.2762, 0.6701, 0.6021]
project_initial_pose = true

[controller]
kind = "hybrid_wrench"
c = 1.0
k_p = {k_p}
k_omega = 2.0
k_v = 2.0
delta = 0.3

[sampling]
period = 0.1
"""


def _cli(tmp_path, k_p):
    path = tmp_path / f"kp{k_p:g}.toml"
    path.write_text(DIVERGING.format(k_p=k_p))
    out = tmp_path / f"out{k_p:g}"
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    return proc, out


def test_drawable_samples():
    x = np.tile([1.0, 0, 0, 0, 0, 0, 0, 0], (5, 1))
    assert drawable_samples(x) == 5
    x[3, 0] = 2.0  # not a unit dual quaternion
    assert drawable_samples(x) == 3
    x[1, 4] = np.nan
    assert drawable_samples(x) == 1
    assert drawable_samples(np.full((4, 8), np.inf)) == 0


def test_a_run_that_diverges_is_drawn_up_to_its_last_unit_pose(tmp_path):
    proc, out = _cli(tmp_path, 1e5)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("dqhybrid run: warning: diverging: figures drawn up to t = ")
    assert "the run diverged" in lines[0]
    assert (out / "figures" / "pose.png").stat().st_size > 0 and (out / "trajectory.npz").exists()


def test_a_run_that_ends_early_writes_its_figures_and_exits_1(tmp_path):
    proc, out = _cli(tmp_path, 1e8)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "ended early" in proc.stderr and "NONFINITE" in proc.stderr
    assert (out / "figures" / "pose.png").exists() and (out / "metrics.json").exists()


def test_the_end_is_marked_on_the_figure(tmp_path):
    result = run_scenario(loads_scenario(DIVERGING.format(k_p=1e5)))
    n = drawable_samples(result.arrays["x_e"])
    assert 2 <= n < len(result.arrays["t"])
    with pytest.warns(RunFiguresWarning, match="figures drawn up to"):
        paths = render_run(result, tmp_path)
    assert {p.name for p in paths} == {"pose.png", "pose.svg"}
    svg = (tmp_path / "pose.svg").read_text()
    assert "the run diverged at" in svg  # the mark's text, beside a dashed line at the last drawn sample


def test_a_run_with_nothing_to_draw_gets_no_figure_and_one_line(tmp_path):
    result = run_scenario(loads_scenario(DIVERGING.format(k_p=1e5)))
    x = result.arrays["x_e"].copy()
    x[1:] = np.nan
    broken = dataclasses.replace(result, arrays={**result.arrays, "x_e": x})
    with pytest.warns(RunFiguresWarning, match="no figures") as rec:
        assert render_run(broken, tmp_path) == []
    assert len(str(rec[0].message).splitlines()) == 1
    assert not list(tmp_path.iterdir())
