"""Tracking at the kinematic level: xi = x_e^-1 xi_d x_e + (the law's feedback on x_e) makes the error move as
the regulation loop does; scenario files with moving references."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import Continuous, ContinuousLog, Discontinuous, EtaGaussian, HybridAttitude, HybridHysteresis
from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import ScenarioError, loads_scenario
from dqhybrid.systems import RigidBodyKinematics, SampledTrajectory, ScrewMotion, Waypoints, simulate

RNG = np.random.default_rng(13)
SCREW = ScrewMotion(twist=(0.3, -0.2, 0.5, 0.1, 0.2, -0.1), start=tuple(A.normalize(RNG.standard_normal(8))))
LAWS = [
    HybridHysteresis(1.0, 1.0, 0.3),
    HybridHysteresis(1.0, 1.0, 0.3, h0=1),
    Discontinuous(1.0),
    Continuous(1.0, 1.0),
    ContinuousLog(1.0),
    HybridAttitude(1.0, 0.3),
]


def _error0():
    q = np.array([-0.5, 0.6, -0.5, 0.0])
    q[3] = np.sqrt(1 - q @ q)  # eta0 = -0.5: with h0 = 1 the hybrid law jumps at once
    return A.from_rotation_translation(q, [0.3, -0.2, 0.5], frame="body")


@pytest.mark.parametrize("law", LAWS, ids=lambda c: f"{type(c).__name__}{'_h0' if getattr(c, 'h0', None) else ''}")
def test_tracking_a_screw_motion_matches_regulation_from_the_same_error(law):
    # continuous time, noise-free: the tracking loop's error equals the regulation loop's at every checked time
    xe0 = _error0()
    x0 = A.mul(SCREW.x_d(0.0), xe0)
    worst = 0.0
    for horizon in (0.4, 1.3, 3.0):
        tr = simulate(RigidBodyKinematics(), law, x0, horizon, reference=SCREW, rtol=1e-12, atol=1e-13)
        rg = simulate(RigidBodyKinematics(), law, xe0, horizon, rtol=1e-12, atol=1e-13)
        worst = max(worst, np.abs(np.asarray(tr.error)[-1] - np.asarray(rg.error)[-1]).max())
        np.testing.assert_array_equal(np.asarray(tr.memory)[-1], np.asarray(rg.memory)[-1])
        assert np.asarray(tr.j)[-1] == np.asarray(rg.j)[-1]
    assert worst <= 1e-9, worst


def test_without_feedforward_the_equivalence_fails(monkeypatch):
    # the check above can fail: with the feed-forward taken out, the tracking loop's error lags the
    # regulation loop's by much more than round-off
    from dqhybrid.control import _laws

    monkeypatch.setattr(_laws, "twist_feedforward", lambda *a: (0.0,) * 6)
    law = HybridHysteresis(1.0, 1.0, 0.3)
    xe0 = _error0()
    tr = simulate(RigidBodyKinematics(), law, A.mul(SCREW.x_d(0.0), xe0), 1.3, reference=SCREW, rtol=1e-12, atol=1e-13)
    rg = simulate(RigidBodyKinematics(), law, xe0, 1.3, rtol=1e-12, atol=1e-13)
    assert np.abs(np.asarray(tr.error)[-1] - np.asarray(rg.error)[-1]).max() > 0.1


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_tracking_under_noise_runs_on_both_backends_alike(backend):
    ts = (0.0, 1.0, 2.5, 4.0)
    ref = SampledTrajectory(times=ts, poses=tuple(tuple(SCREW.x_d(t)) for t in ts))
    x0 = np.stack([A.mul(ref.x_d(0.0), _error0()), A.normalize(RNG.standard_normal(8))])
    kw = dict(period=0.01, reference=ref, measurement=EtaGaussian(0.2), seed=3)
    a = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3), x0, 4.0, backend="numpy", **kw)
    b = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3), x0, 4.0, backend=backend, **kw)
    np.testing.assert_allclose(b.x, a.x, rtol=1e-12, atol=1e-13)
    assert np.all(1 - np.abs(np.asarray(b.error)[-1, :, 0]) < 0.05)


TRACK = """
[scenario]
name = "track"
horizon = 3.0
seed = 1
[plant]
kind = "rigid_body"
initial_pose = [1, 0, 0, 0, 0, 0, 0, 0]
[reference]
kind = "waypoints"
times = [0.0, 1.0, 3.0]
poses = [[1, 0, 0, 0, 0, 0, 0, 0], [0.8775825618903728, 0, 0, 0.479425538604203, 0, 0.1, 0, 0], [0, 1, 0, 0, 0, 0, 0, 0]]
[controller]
kind = "hybrid"
k = 2.0
delta = 0.3
[sampling]
period = 0.01
[noise]
kind = "eta_gaussian"
std = 0.05
"""


def test_a_tracking_scenario_runs():
    s = loads_scenario(TRACK, "track.toml")
    ref = s.reference.build()
    assert isinstance(ref, Waypoints) and ref.span == (0.0, 3.0)
    r = run_scenario(s)
    assert r.metrics["n_switches"] >= 0 and np.isfinite(r.metrics["final_rotation_error"])


def _bad(old, new):
    assert old in TRACK
    return TRACK.replace(old, new)


@pytest.mark.parametrize(
    "text, match",
    [
        (
            _bad("times = [0.0, 1.0, 3.0]", "times = [0.0, 1.0, 1.0]"),
            r"reference\.times = \[0\.0, 1\.0, 1\.0\]: expected strictly increasing, got times\[1\] = 1 >= times\[2\] = 1$",
        ),
        (
            _bad("[0, 1, 0, 0, 0, 0, 0, 0]]", "[0, 2, 0, 0, 0, 0, 0, 0]]"),
            r"reference\.poses = .*: expected unit dual quaternions, got poses\[2\]",
        ),
        (
            _bad("times = [0.0, 1.0, 3.0]", "times = [0.0, 1.0, 2.0]"),
            r"reference\.times = \[0\.0, 2\.0\]: expected times covering the run's \[0, 3\] s",
        ),
        (
            _bad('kind = "waypoints"\ntimes = [0.0, 1.0, 3.0]', 'kind = "sampled"\ntimes = [0.0]'),
            r"reference\.times = \[0\.0\]: expected to have at least 2 entries \(one per pose\), got 1$",
        ),
        (
            _bad("times = [0.0, 1.0, 3.0]", "times = [0.0, 1.0, 3.0, 4.0]"),
            r"reference\.poses = .*: expected as many as the times, got 3 poses and 4 times$",
        ),
        (_bad("times = [0.0, 1.0, 3.0]", "times = [0.0, 1.0, nan]"), r"reference\.times\[2\] = nan: expected a finite"),
    ],
)
def test_bad_references_in_scenario_files_get_one_line_errors(text, match):
    with pytest.raises(ScenarioError, match=r"^track\.toml: " + match):
        loads_scenario(text, "track.toml")


def test_the_cli_says_one_line_and_exits_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(_bad("times = [0.0, 1.0, 3.0]", "times = [0.0, 1.0, 1.0]"))
    p = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", str(f), "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "strictly increasing" in p.stderr
