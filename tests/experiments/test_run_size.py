"""Runs too long to keep are refused before they start, with the way to get summaries only;
``--summary-only`` gives them; long numpy runs report progress."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import ScenarioError, builtin_scenario_path, loads_scenario
from dqhybrid.systems import RigidBodyKinematics, simulate
from dqhybrid.systems.simulate import MAX_SAMPLES, RunTooLargeError, saved_bytes

X0 = np.array([0.1, 0.0, 0.0, 0.99498743710662, 0.0, 0.0, 0.0, 0.0])


def _exp1(**replace: str) -> str:
    text = builtin_scenario_path("exp1_hybrid").read_text()
    for old, new in replace.items():
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize(
    "old, new, pattern",
    [
        ("horizon = 60.0", "horizon = 1e12", r"sampling\.period = 0\.01: expected at most 1e\+09 periods .*1e\+14"),
        ("period = 0.01", "period = 1e-300", r"sampling\.period = 1e-300: expected at most 1e\+09 periods .*6e\+301"),
    ],
)
def test_absurd_sizes_are_refused_when_the_file_is_read(old, new, pattern):
    with pytest.raises(ScenarioError, match=pattern):
        loads_scenario(_exp1(**{old: new}), "x.toml")


def test_simulate_refuses_absurd_sample_counts_and_oversized_saves_before_running():
    plant, law = RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3)
    with pytest.raises(ValueError, match=r"at most 1e\+09 samples per run, got horizon / period = 1e\+14"):
        simulate(plant, law, X0, 1e12, period=0.01)
    n = 10**6
    need = saved_bytes(plant, law, n)
    assert need == (n + 1) * (8 * (8 + 2 * 8 + 1 + 6) + 560)
    with pytest.raises(
        RunTooLargeError,
        match=r"save='all' would keep 1000001 samples .* above max_save_bytes = "
        r"1 MiB: keep summaries only \(save='summary'\)",
    ):
        simulate(plant, law, X0, 1e4, period=0.01, max_save_bytes=2**20)
    with pytest.raises(RunTooLargeError):
        simulate(plant, law, X0, 100.0, period=0.01, max_save_bytes=2**16)
    sol = simulate(plant, law, X0, 100.0, period=0.01, save="summary", max_save_bytes=2**16, backend="numpy")
    assert sol.x.shape[0] == 0 and float(sol.summary.final_x[0]) > 0.99
    assert MAX_SAMPLES == 10**9


def test_progress_is_reported_by_the_numpy_loop():
    seen = []
    simulate(
        RigidBodyKinematics(),
        HybridHysteresis(1.0, 1.0, 0.3),
        X0,
        30.0,
        period=0.01,
        measurement=EtaGaussian(0.1),
        seed=1,
        backend="numpy",
        progress=lambda d, t: seen.append((d, t)),
    )
    assert seen[0] == (1024, 3000) and seen[-1] == (3000, 3000)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_summary_only_run_matches_the_full_run():
    text = _exp1(**{"horizon = 60.0": "horizon = 5.0"})
    full = run_scenario(loads_scenario(text))
    summ = run_scenario(loads_scenario(text), save="summary")
    assert summ.arrays == {} and summ.metrics["summary_only"]
    assert summ.metrics["n_switches"] == full.metrics["n_switches"]
    assert summ.metrics["final_eta"] == pytest.approx(float(full.arrays["x_e"][-1, 0]), abs=1e-12)
    assert summ.metrics["rotation_travelled"] == pytest.approx(full.metrics["rotation_travelled"], rel=1e-9)


def test_cli_too_large_says_how_to_get_summaries_and_summary_only_works(tmp_path):
    (tmp_path / "long.toml").write_text(
        _exp1(**{"horizon = 60.0": "horizon = 1e6", 'backend = "numpy"': 'backend = "compiled"'})
    )
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "long.toml", "--out", "o"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "about 23.1 GiB, above max_save_bytes = 4 GiB: keep summaries only (--summary-only)" in proc.stderr
    assert not (tmp_path / "o").exists()
    (tmp_path / "short.toml").write_text(_exp1(**{"horizon = 60.0": "horizon = 5.0"}))
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "short.toml", "--out", "s", "--summary-only"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    # the summary-only run keeps its Solution's summary (no samples, so no table)
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == ["manifest.json", "metrics.json", "trajectory.npz"]
    assert json.loads((tmp_path / "s" / "metrics.json").read_text())["summary_only"] is True


@pytest.mark.parametrize("save", ["all", "summary"])
def test_progress_is_reported_by_the_compiled_loops(save):
    seen = []
    simulate(
        RigidBodyKinematics(),
        HybridHysteresis(1.0, 1.0, 0.3),
        np.stack([X0, X0, X0]),
        30.0,
        period=0.01,
        measurement=EtaGaussian(0.1),
        seed=1,
        backend="compiled",
        save=save,
        progress=lambda d, t: seen.append((d, t)),
    )
    assert seen and seen[-1] == (3000, 3000) and all(t == 3000 for _, t in seen)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
