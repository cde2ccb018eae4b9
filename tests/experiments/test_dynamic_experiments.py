"""The experiments beyond the paper: their scenario files encode the published settings, their rules can fail."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid.algebra import translation
from dqhybrid.experiments.dynamics import mst, robustness, spacecraft
from dqhybrid.experiments.paper import EXPERIMENTS, ExperimentResult

V = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)


@pytest.mark.parametrize("reading, inertia, k_omega", [("crassidis", 10 * V, 1.0), ("hsl", (10.0, 20.0, 30.0), 4.0)])
def test_the_mst_files_hold_both_readings_and_both_examples(reading, inertia, k_omega):
    exp = EXPERIMENTS["mst"]
    for law, delta in (("hybrid", 0.4), ("discontinuous", 0.0), ("unwinding", 2.0)):
        for ex in mst.EXAMPLES:
            scn = exp.load(mst.scenario_name(reading, ex, law))
            plant, ctl = scn.plant.build(), scn.controller.build()
            np.testing.assert_allclose(np.diag(plant.inertia_matrix), inertia, rtol=1e-15)
            assert (ctl.c, ctl.k_omega, ctl.delta, ctl.h0) == (1.0, k_omega, delta, 1)
            assert scn.horizon == 70.0 and dict(scn.noise.params) == {"m_max": 0.2}
            q = np.array(scn.plant.initial_pose[:4])
            w = np.array(scn.plant.initial_twist[:3])
            if ex == "ex1":
                np.testing.assert_allclose(q, np.r_[0.0, V], atol=1e-15)
                np.testing.assert_array_equal(w, 0.0)
            else:
                np.testing.assert_allclose(q, np.r_[-0.2, np.sqrt(0.96) * V], atol=1e-15)
                np.testing.assert_allclose(w, 0.5 * V, atol=1e-15)


def test_the_spacecraft_files_hold_filipe_tsiotras_initial_state_and_gains():
    exp = EXPERIMENTS["spacecraft"]
    q = np.array([0.3320, 0.4618, 0.1917, 0.7999])
    for (_law, start), name in spacecraft.RUNS.items():
        scn = exp.load(name)
        pose = np.array(scn.plant.initial_pose)
        sign = 1.0 if start == "q0" else -1.0
        np.testing.assert_allclose(pose[:4], sign * q / np.linalg.norm(q), atol=1e-12)
        np.testing.assert_allclose(translation(pose, frame="body"), [2.0, 2.0, 2.0], atol=1e-4)  # printed to 4 digits
        assert scn.plant.initial_twist == (0.1,) * 6 and dict(scn.plant.params)["mass"] == 100.0
    ft = exp.load(spacecraft.RUNS[("continuous", "q0")]).controller.build()
    assert (ft.k_r, ft.k_q, ft.k_v, ft.k_omega) == (0.05, 0.25, 15.0, 15.0)
    hyb = exp.load(spacecraft.RUNS[("hybrid", "q0")]).controller.build()
    # matched to the continuous law's linearisation at the target
    assert hyb.c == 1 + ft.k_omega * ft.k_q and hyb.k_v == ft.k_v + 100.0 * ft.k_r / 2
    assert hyb.k_p == 2 * (0.5 + ft.k_v * ft.k_r / 2) and hyb.k_omega == ft.k_omega


def _map_result(means, calm=1.0, chatter=1.0):
    cells = {}
    for i, d in enumerate(robustness.DELTAS):
        for j, s in enumerate(robustness.STDS):
            cells[f"delta={d:g},std={s:g}"] = {
                "delta": d,
                "std": s,
                "switches_mean": means(i, j),
                "frac_calm": calm,
                "frac_chattering": chatter,
                "frac_final_eta": 1.0,
            }
    return ExperimentResult("dyn_robustness", "map", "ok", {}, {"cells": cells}, {})


def test_the_map_rules_follow_the_numbers():
    exp = EXPERIMENTS["dyn_robustness"]
    good = {c["id"]: c["holds"] for c in exp.judge(_map_result(lambda i, j: 10.0 * j / (1 + i)))}
    assert good == {"DM1": True, "DM2": True}
    rising = {c["id"]: c["holds"] for c in exp.judge(_map_result(lambda i, j: float(i * j)))}
    assert rising["DM1"] is False
    assert {c["id"]: c["holds"] for c in exp.judge(_map_result(lambda i, j: 0.0, calm=0.5))}["DM2"] is False


def test_the_mst_rules_fail_when_the_unwinding_law_is_not_the_longest():
    exp = EXPERIMENTS["mst"]
    cell1 = {
        law: {"frac_chattering": 1.0, "switches_median": 50.0, "frac_calm": 1.0, "switches_max": 0.0}
        for law in mst.LAWS
    }
    cell2 = {
        law: {"rotation_travelled_median": r, "torque_effort_median": 1.0 + r}
        for law, r in zip(mst.LAWS, (3.0, 2.0, 2.5))
    }  # hybrid the longest
    measured = {f"{r}.ex1": cell1 for r in mst.READINGS} | {f"{r}.ex2": cell2 for r in mst.READINGS}
    res = ExperimentResult("mst", "MST", "ok", {"period_s": 0.001}, measured, {})
    holds = {(c["id"], c["reading"]): c["holds"] for c in exp.judge(res)}
    assert holds[("MST1", "hsl")] is True and holds[("MST2", "crassidis")] is False
