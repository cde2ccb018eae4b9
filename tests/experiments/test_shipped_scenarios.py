"""Every shipped scenario runs through ``dqhybrid run`` with its figures.

Each file of ``dqhybrid scenarios`` runs in-process over a short horizon (``--horizon``: twenty
of its periods, at most its own horizon), figures on, and must exit 0 with ``trajectory.npz``,
``metrics.json``, ``manifest.json`` and at least the pose figure written. One arm scenario with
a moving reference (the kind that once ended in a traceback while drawing its snapshots) also
runs through a subprocess, as a user's shell runs it, and over its whole horizon in-process.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import pytest

from dqhybrid.cli.main import main
from dqhybrid.experiments.scenario import builtin_scenarios, load_scenario

SHIPPED = sorted(builtin_scenarios())

#: periods of the short horizon each shipped scenario runs over here
N_PERIODS = 20


def _short_horizon(name: str) -> float:
    scn = load_scenario(builtin_scenarios()[name])
    return min(scn.horizon, N_PERIODS * scn.sampling.period)


def _written(out):
    return sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())


def test_there_are_shipped_scenarios_of_every_plant():
    kinds = {load_scenario(builtin_scenarios()[n]).plant.kind for n in SHIPPED}
    assert len(SHIPPED) >= 60
    assert {"rigid_body", "rigid_body_dynamics", "manipulator", "manipulator_dynamics"} <= kinds, kinds


@pytest.mark.parametrize("name", SHIPPED)
def test_each_shipped_scenario_runs_with_figures(name, tmp_path, capsys):
    out = tmp_path / "out"
    with warnings.catch_warnings():
        # a short horizon may not converge, an arm may touch a limit: warnings, not failures here
        warnings.simplefilter("ignore")
        rc = main(["run", name, "--out", str(out), "--horizon", repr(_short_horizon(name)), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 0, f"{name}: exit {rc}: {err[-2000:]}"
    files = _written(out)
    for required in ("trajectory.npz", "metrics.json", "manifest.json", "figures/pose.png", "figures/pose.svg"):
        assert required in files, (name, files)
    if load_scenario(builtin_scenarios()[name]).plant.kind.startswith("manipulator"):
        assert "figures/snapshots.png" in files, (name, files)


def test_an_arm_tracking_a_moving_reference_runs_through_the_shell(tmp_path):
    out = tmp_path / "track"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "track_comau_hybrid", "--out", str(out), "--horizon", "0.5"],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert {"figures/pose.png", "figures/snapshots.png", "trajectory.npz"} <= set(_written(out))


def test_a_horizon_the_period_does_not_divide_is_one_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "exp1_hybrid", "--out", str(tmp_path / "o"), "--horizon", "0.0123"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "--horizon 0.0123" in proc.stderr and "divides scenario.horizon" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_with_horizon_revalidates_and_keeps_the_rest():
    scn = load_scenario(builtin_scenarios()["track_comau_hybrid"])
    short = scn.with_horizon(0.5)
    assert short.horizon == 0.5 and scn.horizon != 0.5
    assert short.plant == scn.plant and short.controller == scn.controller and short.reference == scn.reference
