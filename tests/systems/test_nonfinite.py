"""An overflowing sampled loop ends NONFINITE at its last finite sample, without warnings, on both backends;
absurd magnitudes and coerced types are refused where they are declared."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.hybrid import TerminationCause
from dqhybrid.params import MAGNITUDE_LIMIT
from dqhybrid.systems import RigidBodyKinematics, simulate

X0 = np.array([0.2, 0.0, 0.0, 0.9797958971132712, -10.0, 5.0, 3.0, 0.0])


def _x0():
    from dqhybrid.algebra import normalize

    return normalize(X0)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_an_unstable_sampled_gain_ends_nonfinite_at_the_last_finite_sample(backend):
    # k T = 1e7 >> 2: the sampled loop multiplies the error by ~1e7 per sample and overflows float64
    ctrl = HybridHysteresis(1e9, 1e9, 0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning: the overflow is a result, not a warning
        sol = simulate(
            RigidBodyKinematics(), ctrl, _x0(), 10.0, period=0.01, measurement=EtaGaussian(0.1), seed=3, backend=backend
        )
    assert sol.termination is TerminationCause.NONFINITE
    k = len(sol.t) - 1
    assert 0 < k < 1000 and sol.t[-1] == pytest.approx(0.01 * k)
    for a in (sol.x, sol.error, sol.memory, sol.u, sol.y):
        assert np.all(np.isfinite(a))
    assert sol.x.shape == (k + 1, 8) and sol.u.shape == (k, 6)
    assert sol.summary.n_switches.shape == ()  # summaries of what was simulated


def test_both_backends_stop_at_the_same_sample_with_the_same_samples():
    ctrl = HybridHysteresis(1e9, 1e9, 0.3)
    a = simulate(
        RigidBodyKinematics(), ctrl, _x0(), 10.0, period=0.01, measurement=EtaGaussian(0.1), seed=3, backend="numpy"
    )
    b = simulate(
        RigidBodyKinematics(), ctrl, _x0(), 10.0, period=0.01, measurement=EtaGaussian(0.1), seed=3, backend="compiled"
    )
    assert len(a.t) == len(b.t)
    np.testing.assert_allclose(b.x, a.x, rtol=1e-9, atol=0)
    assert int(a.summary.n_switches) == int(b.summary.n_switches)


def test_a_stable_run_still_ends_t_end():
    sol = simulate(
        RigidBodyKinematics(),
        HybridHysteresis(1.0, 1.0, 0.3),
        _x0(),
        1.0,
        period=0.01,
        measurement=EtaGaussian(0.1),
        seed=3,
        backend="numpy",
    )
    assert sol.termination is TerminationCause.T_END and len(sol.t) == 101


def test_summary_only_runs_report_nonfinite():
    ctrl = HybridHysteresis(1e9, 1e9, 0.3)
    for backend in ("numpy", "compiled"):
        sol = simulate(
            RigidBodyKinematics(),
            ctrl,
            np.stack([_x0(), _x0()]),
            10.0,
            period=0.01,
            measurement=EtaGaussian(0.1),
            seed=3,
            backend=backend,
            save="summary",
        )
        assert sol.termination is TerminationCause.NONFINITE, backend


@pytest.mark.parametrize(
    "value, exc, pattern",
    [
        ("2", TypeError, r"Expected k1 to be a real number, got str '2'"),
        (True, TypeError, r"Expected k1 to be a real number, got bool True"),
        (np.True_, TypeError, r"Expected k1 to be a real number, got bool"),
        (1e300, ValueError, r"Expected k1 of magnitude at most 1e\+12, got 1e\+300"),
        (-1e13, ValueError, r"Expected k1 of magnitude at most 1e\+12"),
        (float("inf"), ValueError, r"Expected k1 > 0 and finite, got inf"),
    ],
)
def test_api_gains_are_not_coerced(value, exc, pattern):
    with pytest.raises(exc, match=pattern):
        HybridHysteresis(value, 1.0, 0.3)
    assert HybridHysteresis(MAGNITUDE_LIMIT, 1.0, 0.3).k1 == MAGNITUDE_LIMIT
    assert HybridHysteresis(np.float32(2), 1.0, 0.3).k1 == 2.0  # a numpy real is a real


def test_noise_level_above_the_limit_is_refused():
    with pytest.raises(ValueError, match="magnitude at most"):
        EtaGaussian(1e200)


def test_cli_overflowing_run_exits_1_with_the_cause(tmp_path):
    from dqhybrid.experiments.scenario import builtin_scenario_path

    text = (
        builtin_scenario_path("exp1_hybrid")
        .read_text()
        .replace("k1 = 0.08", "k1 = 1e12")
        .replace("k2 = 0.08", "k2 = 1e12")
    )
    (tmp_path / "big.toml").write_text(text)
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "big.toml", "--out", "o", "--no-figures", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    # an aliased run (k T = 1e10) that then overflows: each fact on one line, no traceback
    assert len(lines) == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("dqhybrid run: warning: exp1_hybrid: the plant turns by up to")
    assert "ended early at t = " in lines[1] and "NONFINITE" in lines[1], proc.stderr
    assert (tmp_path / "o" / "trajectory.npz").exists()
    (tmp_path / "huge.toml").write_text(text.replace("k1 = 1e12", "k1 = 1e300"))
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "huge.toml", "--out", "p"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "controller.k1 = 1e+300: expected a number of magnitude at most 1e+12" in proc.stderr
