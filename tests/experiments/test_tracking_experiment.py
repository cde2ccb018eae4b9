"""The tracking experiment beyond the paper: its files encode the stated setting, its rules follow the numbers."""

from __future__ import annotations

import numpy as np

from dqhybrid import algebra as A
from dqhybrid.experiments.paper import EXPERIMENTS, ExperimentResult
from dqhybrid.experiments.paper._base import SECTIONS
from dqhybrid.experiments.tracking import kinematic
from dqhybrid.systems import ScrewMotion


def test_the_files_hold_the_spinning_reference_and_the_initial_error():
    exp = EXPERIMENTS["tracking"]
    assert exp.section == "tracking" and SECTIONS["tracking"][0] == "Beyond the paper: tracking"
    for law in kinematic.LAWS:
        scn = exp.load(f"track_spin_{law}")
        ref = scn.reference.build()
        assert isinstance(ref, ScrewMotion) and ref.twist == (0.0, 0.0, 1.0, 0.1, 0.0, 0.0)
        pose = np.array(scn.plant.initial_pose)
        assert abs(pose[0] + 0.1) < 1e-15  # eta_e0 = -0.1
        np.testing.assert_allclose(A.translation(pose, frame="body"), [0.5, 0.0, 0.2], atol=1e-12)
        assert dict(scn.noise.params) == {"std": 0.1} and scn.horizon == 20.0
    slow = exp._scenario("track_spin_hybrid", "k=0.25")
    assert dict(slow.controller.params)["k"] == 0.25 and slow.horizon == 60.0


def _result(switches, rotation, rms):
    measured = {}
    for reading in kinematic.GAINS:
        for law in kinematic.LAWS:
            n = switches[law]
            measured[f"{reading}.{law}"] = {
                "frac_calm": float(n <= 2), "frac_chattering": float(n >= 10), "switches_median": float(n),
                "switches_max": float(n), "error_rotation_median": rotation[law], "extra_rotation_median": 0.0,
                "rms_late_median": rms, "rms_late_max": rms, "frac_final_eta_positive": 0.0, "horizon_s": 20.0}
    return ExperimentResult("tracking", "TK", "ok", {}, measured, {})


def test_the_rules_follow_the_numbers():
    exp = EXPERIMENTS["tracking"]
    sw = {"hybrid": 0, "discontinuous": 30, "continuous": 0, "shortest_path": 40}
    rot = {"hybrid": 3.0, "discontinuous": 3.0, "continuous": 3.4, "shortest_path": 3.0}
    holds = {(c["id"], c["reading"]): c["holds"] for c in exp.judge(_result(sw, rot, 1e-3))}
    assert all(holds.values()) and len(holds) == 3 * len(kinematic.GAINS)
    bad = {(c["id"], c["reading"]): c["holds"] for c in exp.judge(_result({**sw, "shortest_path": 3},
                                                                            {**rot, "continuous": 2.0}, 0.1))}
    assert not any(bad.values())


def test_the_experiment_runs_and_reports(tmp_path):
    import dataclasses

    from dqhybrid.experiments.paper import paper_settings, run_experiment

    res = run_experiment("tracking", dataclasses.replace(paper_settings(quick=True), n_seeds=4), lambda: None)
    assert res.status == "ok" and set(res.measured) == {f"{r}.{law}" for r in kinematic.GAINS
                                                         for law in kinematic.LAWS}
    assert res.measured["k=1.hybrid"]["switches_max"] <= 2
    rows = EXPERIMENTS["tracking"].tables(res)
    assert len(rows) == 3 + len(kinematic.GAINS) * len(kinematic.LAWS)
