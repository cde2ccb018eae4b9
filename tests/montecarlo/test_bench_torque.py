"""The torque-level block of ``dqhybrid bench`` runs and reports (no timing is asserted)."""

import json

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

from dqhybrid.cli.main import main  # noqa: E402
from dqhybrid.montecarlo import bench  # noqa: E402

HORIZON = 0.05
#: The other blocks at their smallest (the kinematic level only).
TINY = {
    "kernel": (16, 20),
    "kernel_pcg64": (16, 20),
    "numpy": (4, 10),
    "dqrobotics_loop": (1, 5),
    "solve_ivp_restart": (1, 3),
}


@pytest.fixture(scope="module")
def result():
    return bench.run_torque_bench(horizon=HORIZON, repeats=2)


def test_each_structure_reports_its_real_time_factor_and_split(result):
    assert set(result["structures"]) == {"body_twist", "wrench"}
    assert result["period"] == 1e-3 and result["threads"]["loop"] == 1 and result["machine"]["cpus_available"] >= 1
    for r in result["structures"].values():
        assert r["samples"] == round(HORIZON / 1e-3) and r["horizon_s"] == pytest.approx(HORIZON)
        assert len(r["repeats_wall_s"]) == 2 and r["wall_s"] == min(r["repeats_wall_s"])
        assert r["real_time_factor"] == pytest.approx(r["horizon_s"] / r["wall_s"])
        assert r["cpu_s"] == min(r["repeats_cpu_s"]) and r["cpu_real_time_factor"] > 0
        us = r["us_per_sample"]
        assert set(us) == {"total", *bench.TORQUE_PARTS} and set(r["fraction"]) == set(bench.TORQUE_PARTS)
        assert us["total"] == pytest.approx(1e6 * r["wall_s"] / r["samples"])
        for part in ("physics", "dynamics", "law"):  # measured: positive, the best of the replays
            assert us[part] > 0 and len(r["repeats_part_s"][part]) == 2
            assert us[part] == pytest.approx(1e6 * min(r["repeats_part_s"][part]) / r["samples"])
        # overhead is the rest: the parts sum to the total, the fractions to 1
        assert sum(us[p] for p in bench.TORQUE_PARTS) == pytest.approx(us["total"])
        assert sum(r["fraction"].values()) == pytest.approx(1.0)
        # the replay is the run: the same next states (MuJoCo) and inputs (the law's kernels)
        assert r["replay_max_dev"]["x"] <= 1e-12 and r["replay_max_dev"]["u"] <= 1e-12


def test_the_table_names_every_structure_and_part(result):
    table = bench.format_torque_table(result)
    for word in ("body_twist", "wrench", "x real time", *bench.TORQUE_PARTS):
        assert word in table
    json.dumps(result)  # JSON-ready


def test_run_torque_bench_rejects_bad_arguments():
    with pytest.raises(ValueError, match="horizon"):
        bench.run_torque_bench(horizon=0.0)
    with pytest.raises(ValueError, match="repeats"):
        bench.run_torque_bench(horizon=HORIZON, repeats=0)
    with pytest.raises(ValueError, match="structure"):
        bench.run_torque_bench(horizon=HORIZON, repeats=1, structures=("joints",))


def test_cli_bench_includes_the_torque_block(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(bench.SIZES, "quick", {**TINY, "torque": (1, 20)})
    out = tmp_path / "b.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert set(data["torque"]["structures"]) == {"body_twist", "wrench"}
    assert data["torque"]["structures"]["wrench"]["samples"] == 20
    assert "torque level" in capsys.readouterr().out


def test_the_torque_block_is_left_out_when_not_asked_for():
    r = bench.run_bench(sizes=TINY)
    assert "torque" not in r and "torque level" not in bench.format_table(r)
