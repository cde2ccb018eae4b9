"""The tracking experiment beyond the paper: its files encode the stated setting, its rules follow the numbers."""

from __future__ import annotations

import numpy as np

from dqhybrid import algebra as A
from dqhybrid.experiments.core import CATALOG, SECTIONS
from dqhybrid.experiments.paper import EXPERIMENTS, ExperimentResult
from dqhybrid.experiments.tracking import kinematic
from dqhybrid.systems import ScrewMotion


def test_the_files_hold_the_spinning_reference_and_the_initial_error():
    exp = EXPERIMENTS["tracking"]
    assert CATALOG.section_of(exp) == "tracking" and SECTIONS["tracking"][0] == "Beyond the paper: tracking"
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
                "frac_calm": float(n <= 2),
                "frac_chattering": float(n >= 10),
                "switches_median": float(n),
                "switches_max": float(n),
                "error_rotation_median": rotation[law],
                "extra_rotation_median": 0.0,
                "rms_late_median": rms,
                "rms_late_max": rms,
                "frac_final_eta_positive": 0.0,
                "horizon_s": 20.0,
            }
    return ExperimentResult("tracking", "TK", "ok", {}, measured, {})


def test_the_rules_follow_the_numbers():
    exp = EXPERIMENTS["tracking"]
    sw = {"hybrid": 0, "discontinuous": 30, "continuous": 0, "shortest_path": 40}
    rot = {"hybrid": 3.0, "discontinuous": 3.0, "continuous": 3.4, "shortest_path": 3.0}
    holds = {(c["id"], c["reading"]): c["holds"] for c in exp.judge(_result(sw, rot, 1e-3))}
    assert all(holds.values()) and len(holds) == 3 * len(kinematic.GAINS)
    bad = {
        (c["id"], c["reading"]): c["holds"]
        for c in exp.judge(_result({**sw, "shortest_path": 3}, {**rot, "continuous": 2.0}, 0.1))
    }
    assert not any(bad.values())


def test_the_experiment_runs_and_reports(tmp_path):
    import dataclasses

    from dqhybrid.experiments.paper import paper_settings, run_experiment

    res = run_experiment("tracking", dataclasses.replace(paper_settings(quick=True), n_seeds=4), lambda: None)
    assert res.status == "ok" and set(res.measured) == {f"{r}.{law}" for r in kinematic.GAINS for law in kinematic.LAWS}
    assert res.measured["k=1.hybrid"]["switches_max"] <= 2
    rows = EXPERIMENTS["tracking"].tables(res)
    assert len(rows) == 3 + len(kinematic.GAINS) * len(kinematic.LAWS)


def test_the_chaser_files_hold_the_target_and_the_negated_attitude():
    from dqhybrid.experiments.tracking import chaser

    exp = EXPERIMENTS["chaser"]
    q = np.array([0.3320, 0.4618, 0.1917, 0.7999])
    for law in chaser.LAWS:
        scn = exp.load(f"chaser_{law}")
        ref = scn.reference.build()
        assert ref.twist == (0.03, -0.02, 0.05, 0.02, 0.0, 0.0)
        pose = np.array(scn.plant.initial_pose)
        np.testing.assert_allclose(pose[:4], -q / np.linalg.norm(q), atol=1e-15)
        np.testing.assert_allclose(A.translation(pose, frame="body"), [2.0, 2.0, 2.0], atol=1e-12)
        # the error twist is 0.1 in every component: the initial twist minus the target's in the chaser's axes
        from dqhybrid.control._laws import twist_feedforward

        a = np.array(twist_feedforward(*pose, *ref.twist))
        np.testing.assert_allclose(np.array(scn.plant.initial_twist) - a, 0.1, atol=1e-14)
        ctl = scn.controller.build()
        assert ctl.mass == 100.0 and ctl.inertia[0] == (22.0, 0.2, 0.5)


def test_the_chaser_rules_follow_the_numbers():
    exp = EXPERIMENTS["chaser"]

    def res(ratio_c, final_c, calm, final_h):
        m = {
            "continuous": {"final_eta_median": final_c, "unwinding_ratio_median": ratio_c, "torque_effort_median": 1.0},
            "hybrid": {
                "final_eta_median": final_h,
                "unwinding_ratio_median": 1.1,
                "torque_effort_median": 1.0,
                "frac_calm": calm,
                "switches_max": 0.0,
            },
        }
        return {c["id"]: c["holds"] for c in exp.judge(ExperimentResult("chaser", "TC", "ok", {}, m, {}))}

    assert res(1.6, 1.0, 1.0, -1.0) == {"TC1": True, "TC2": True}
    assert res(1.0, 1.0, 0.5, -1.0) == {"TC1": False, "TC2": False}
    assert res(1.6, 0.5, 1.0, 0.2) == {"TC1": False, "TC2": False}


def test_the_comau_waypoints_are_the_forward_kinematics_of_the_stated_joints_and_the_rule_can_fail():
    from dqhybrid.experiments.tracking import waypoints
    from dqhybrid.robots import ROBOTS

    exp = EXPERIMENTS["comau_waypoints"]
    comau = ROBOTS["comau_smart_six"]()
    th0, d = np.array([0.1, -0.3, 0.2, 0.4, 0.5, -0.2]), np.array([0.2, 0.1, 0.1, 0.2, 0.15, 0.3])
    for law in waypoints.LAWS:
        scn = exp.load(f"track_comau_{law}")
        ref = scn.reference.build()
        assert ref.times == (0.0, 3.0, 6.0, 9.0) and scn.horizon == 9.0
        for k, p in enumerate(ref.poses):
            np.testing.assert_allclose(p, comau.fkm(th0 + k * d), atol=1e-11)
        np.testing.assert_allclose(
            scn.plant.initial_joints, th0 + 0.05 * np.array([1, -1, 1, 1, -1, 1]), rtol=0, atol=1e-15
        )
    good = {f"{law}.{k}": 1e-3 for law in waypoints.LAWS for k in ("max_rotation_error", "max_translation_error")}

    def holds(values):
        m = {
            law: {k: values[f"{law}.{k}"] for k in ("max_rotation_error", "max_translation_error")}
            for law in waypoints.LAWS
        }
        return exp.judge(ExperimentResult("comau_waypoints", "TW", "ok", {}, m, {}))[0]["holds"]

    assert holds(good) is True and holds({**good, "continuous.max_translation_error": 0.02}) is False
