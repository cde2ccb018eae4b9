"""``dqhybrid bench`` runs and reports (no timing is asserted)."""

import contextlib
import io
import json

import pytest

from dqhybrid.cli.main import main
from dqhybrid.montecarlo import bench

TINY = {
    "kernel": (16, 20),
    "kernel_pcg64": (16, 20),
    "numpy": (4, 10),
    "dqrobotics_loop": (1, 5),
    "solve_ivp_restart": (1, 3),
    "dynamics": (16, 20),
    "dynamics_physics": (16, 20),
    "dynamics_pcg64": (16, 20),
    "dynamics_numpy": (4, 10),
    "stepper": (1, 20),
}


@pytest.fixture(scope="module")
def cli_bench(tmp_path_factory):
    """``(result, printed table)`` of one ``dqhybrid bench --quick --json`` at the TINY sizes: its ``run_bench``
    result as the JSON file holds it and what it printed (``format_table`` of that result)."""
    out = tmp_path_factory.mktemp("bench") / "b.json"
    printed = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(printed):
        mp.setitem(bench.SIZES, "quick", TINY)
        assert main(["bench", "--quick", "--json", str(out)]) == 0
    return json.loads(out.read_text()), printed.getvalue()


def test_run_bench_reports_every_path(cli_bench):
    r, table = cli_bench
    assert {"kernel", "numpy", "solve_ivp_restart"} <= set(r["baselines"])
    assert r["kernel_traj_steps_per_s"] > 0 and r["numpy_traj_steps_per_s"] > 0
    assert set(r["ratios"]) == {f"kernel/{k}" for k in r["baselines"] if k != "kernel"}
    assert r["machine"]["cpus_available"] >= 1
    # every timed run is kept and the best one is the reported throughput
    assert len(r["repeats"]["kernel"]) == bench._REPEATS
    assert r["kernel_traj_steps_per_s"] == max(r["repeats"]["kernel"])
    d = r["dynamics"]
    assert set(d["baselines"]) == set(bench.DYNAMICS) and r["dynamics_traj_steps_per_s"] == d["baselines"]["dynamics"]
    assert set(d["ratios"]) == {f"dynamics/{k}" for k in bench.DYNAMICS if k != "dynamics"}
    assert r["dynamics_traj_steps_per_s"] == max(d["repeats"]["dynamics"])
    assert table == bench.format_table(r) + "\n"
    assert "kernel" in table and "solve_ivp_restart" in table and "dynamics_numpy" in table
    assert "stepper (one call)" in table and r["stepper"]["calls"] == 20


def test_the_stepper_block_reports_each_case_against_its_bare_kernels():
    r = bench.run_stepper_bench(calls=30, repeats=2)
    assert set(r["cases"]) == set(bench.STEPPER_CASES) and r["calls"] == 30
    for c in r["cases"].values():
        assert c["compiled"] and c["stepper_us"] > 0 and c["bare_kernel_us"] > 0 and c["numpy_us"] > 0
        assert c["stepper_us"] == min(c["repeats_us"]["stepper"]) and len(c["repeats_us"]["bare_kernel"]) == 2
        assert c["ratio"] == c["stepper_us"] / c["bare_kernel_us"]
    assert "bare kernel us" in bench.format_stepper_table(r) and "update and output" in r["bare_kernel"]
    assert bench.SIZES["quick"]["stepper"][1] >= 1000 and "stepper" in bench.SIZES["full"]


def test_the_dynamic_level_is_left_out_when_not_asked_for():
    r = bench.run_bench(sizes={k: v for k, v in TINY.items() if not k.startswith("dynamics") and k != "stepper"})
    assert "dynamics" not in r and "dynamic level" not in bench.format_table(r)
    assert "stepper" not in r and "stepper (one call)" not in bench.format_table(r)


def test_cli_bench_writes_json(cli_bench):
    data, printed = cli_bench
    for key in (
        "kernel_traj_steps_per_s",
        "numpy_traj_steps_per_s",
        "baselines",
        "ratios",
        "machine",
        "dynamics_traj_steps_per_s",
        "dynamics",
        "stepper",
    ):
        assert key in data
    assert set(data["stepper"]["cases"]) == set(bench.STEPPER_CASES)
    assert "traj-steps/s" in printed


def test_cli_bench_unwritable_json(tmp_path, capsys):
    assert main(["bench", "--quick", "--json", str(tmp_path / "no" / "b.json")]) == 2
    assert "--json" in capsys.readouterr().err


def test_run_sweep_bench_reports_end_to_end_kernel_and_ratio(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text("""
seed = 1
trials = 8
[base]
controller = { kind = "hybrid", k1 = 1.0, k2 = 1.0, delta = 0.3 }
noise = { kind = "eta_gaussian", std = 0.1 }
period = 0.01
horizon = 0.1
initial = { kind = "uniform_random" }
[grid]
"noise.std" = [0.0, 0.2]
""")
    r = bench.run_sweep_bench([str(f)], repeats=2)
    t = r["files"]["tiny.toml"]
    assert t["traj_steps"] == 2 * 8 * 10 and t["cells"] == 2 and t["trials"] == 8
    assert len(t["repeats"]["end_to_end"]) == len(t["repeats"]["kernel"]) == 2
    assert t["end_to_end_traj_steps_per_s"] == max(t["repeats"]["end_to_end"])
    assert t["ratio"] == t["end_to_end_traj_steps_per_s"] / t["kernel_traj_steps_per_s"]
    assert "tiny.toml" in bench.format_sweep_table(r) and "ratio" in bench.format_sweep_table(r)
    assert bench.run_sweep_bench([str(f)], trials=3, repeats=1)["files"]["tiny.toml"]["traj_steps"] == 2 * 3 * 10
