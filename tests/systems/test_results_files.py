"""Results files: ``Solution.save`` / ``Solution.load`` round-trip every field exactly (npz and Parquet,
several backends and batch shapes, summaries, hybrid arcs), record units and component names, refuse
another schema in one line, and never leave a half-written file; ``dqhybrid run``'s files load back
(``Solution.load(run_dir)``, ``pandas.read_parquet``) and its metrics carry units."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import small_scenario

from dqhybrid import algebra as A
from dqhybrid.control import EtaGaussian, HybridHysteresis, HybridPoseWrench
from dqhybrid.control.noise import Sensors, TwistGaussian
from dqhybrid.hybrid import TerminationCause, check_hybrid_arc
from dqhybrid.systems import RigidBodyDynamics, RigidBodyKinematics, Solution, Summary, simulate

FORMATS = ["npz", "parquet"]
LAW = HybridHysteresis(1.0, 1.0, 0.3)


def _poses(shape, seed=0):
    rng = np.random.default_rng(seed)
    q = A.quat_exp(rng.normal(size=shape + (3,)))
    return A.from_rotation_translation(q, rng.normal(size=shape + (3,)), frame="body")


def assert_same_solution(a: Solution, b: Solution) -> None:
    """Every stored field of ``a`` equals ``b``'s: values, dtypes and shapes (the components aside)."""
    for f in dataclasses.fields(Solution):
        if f.name in ("plant", "controller", "measurement", "reference", "system"):
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if f.name == "summary":
            assert (va is None) == (vb is None)
            if va is not None:
                for g in dataclasses.fields(va):
                    x, y = getattr(va, g.name), getattr(vb, g.name)
                    assert (x is None) == (y is None), g.name
                    if x is not None:
                        x, y = np.asarray(x), np.asarray(y)
                        assert x.dtype == y.dtype and x.shape == y.shape, g.name
                        np.testing.assert_array_equal(x, y, err_msg=g.name)
        elif f.name == "arc":
            assert (va is None) == (vb is None)
            if va is not None:
                for k in ("t", "j", "x"):
                    x, y = getattr(va, k), getattr(vb, k)
                    assert x.dtype == y.dtype and x.shape == y.shape
                    np.testing.assert_array_equal(x, y)
                assert (va.termination, va.message, va.priority) == (vb.termination, vb.message, vb.priority)
        elif f.name == "extras":
            assert set(va) == set(vb)
            for k in va:
                assert va[k].dtype == vb[k].dtype and va[k].shape == vb[k].shape, k
                np.testing.assert_array_equal(va[k], vb[k], err_msg=k)
        elif isinstance(va, np.ndarray) or isinstance(vb, np.ndarray):
            assert va.dtype == vb.dtype and va.shape == vb.shape, f.name
            np.testing.assert_array_equal(va, vb, err_msg=f.name)
        else:
            assert va == vb and type(va) is type(vb), (f.name, va, vb)


def _roundtrip(sol, tmp_path, fmt, **kw):
    path = sol.save(tmp_path / f"sol.{fmt}", **kw)
    back = Solution.load(path)
    assert_same_solution(sol, back)
    return back


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("backend", ["numpy", "compiled"])
@pytest.mark.parametrize("shape", [(), (3,), (2, 2)], ids=str)
@pytest.mark.parametrize("save", ["all", "summary"])
def test_sampled_runs_round_trip_exactly(tmp_path, fmt, backend, shape, save):
    sol = simulate(
        RigidBodyKinematics(),
        LAW,
        _poses(shape, seed=len(shape)),
        0.2,
        period=0.01,
        measurement=EtaGaussian(0.3),
        seed=[4, 2] if shape else 7,
        backend=backend,
        save=save,
    )
    back = _roundtrip(sol, tmp_path, fmt)
    assert back.batch_shape == sol.batch_shape == shape
    if fmt == "parquet":  # the file's table is to_pandas()'s
        pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "sol.parquet"), sol.to_pandas())
    assert back.summary is not None and back.n_switches.shape == shape
    if save == "all":  # the loaded samples are a hybrid arc of the same closed loop
        one = Solution.load(tmp_path / f"sol.{fmt}", plant=sol.plant, controller=sol.controller)
        idx = (0,) * len(shape)
        check_hybrid_arc(one.hybrid_arc(idx), dataclasses.replace(one, reference=sol.reference).hybrid_system(idx))


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_continuous_run_keeps_its_hybrid_arc(tmp_path, fmt):
    sol = simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.95), _poses(()) * -1, 3.0)
    assert sol.arc is not None and sol.arc.n_jumps >= 0
    back = _roundtrip(sol, tmp_path, fmt)
    assert back.backend == "continuous" and back.period is None and back.summary is None
    assert back.hybrid_arc().message == sol.arc.message
    assert back.system is None  # callables are not stored


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_wrench_level_run_and_a_nonfinite_end_round_trip(tmp_path, fmt):
    body = RigidBodyDynamics(mass=2.0, inertia=[[1.0, 0, 0], [0, 1.5, 0], [0, 0, 2.0]])
    x0 = np.concatenate([_poses(()), np.zeros(6)])
    law = HybridPoseWrench(c=1.0, k_p=1.0, k_omega=2.0, k_v=2.0, delta=0.3)
    sol = simulate(
        body, law, x0, 0.3, period=0.01, seed=1, measurement=Sensors(EtaGaussian(0.1), TwistGaussian(0.01, 0.01))
    )
    _roundtrip(sol, tmp_path, fmt)
    meta = _meta(tmp_path / f"sol.{fmt}")
    assert meta["arrays"]["u"]["names"] == ["f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z"]
    assert meta["arrays"]["u"]["units"] == ["N"] * 3 + ["N·m"] * 3
    assert meta["arrays"]["x"]["names"][8:] == ["w_x", "w_y", "w_z", "v_x", "v_y", "v_z"]
    assert meta["arrays"]["x"]["units"][8:] == ["rad/s"] * 3 + ["m/s"] * 3
    assert meta["arrays"]["y"]["names"][8:11] == ["w_x", "w_y", "w_z"] and not meta["arrays"]["y"]["generic"]
    bad = simulate(RigidBodyKinematics(), HybridHysteresis(1e9, 1e9, 0.3), _poses(()), 10.0, period=0.01)
    assert bad.termination is TerminationCause.NONFINITE
    assert _roundtrip(bad, tmp_path, fmt).termination is TerminationCause.NONFINITE


def _meta(path):
    if str(path).endswith(".npz"):
        with np.load(path) as z:
            return json.loads(str(z["__dqhybrid__"][()]))
    return json.loads(pq.read_schema(path).metadata[b"dqhybrid"])


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_array_has_units_and_component_names(tmp_path, fmt):
    sol = simulate(RigidBodyKinematics(), LAW, _poses(()), 0.05, period=0.01, measurement=EtaGaussian(0.1), seed=1)
    sol.save(tmp_path / f"s.{fmt}")
    meta = _meta(tmp_path / f"s.{fmt}")
    assert meta["schema"] == Solution.schema == "dqhybrid-solution/1"
    arrays = meta["arrays"]
    assert arrays["t"]["unit"] == "s" and arrays["j"]["unit"] == "1"
    assert arrays["x"]["names"] == ["eta", "mu_x", "mu_y", "mu_z", "eta'", "mu'_x", "mu'_y", "mu'_z"]
    assert arrays["x"]["units"] == ["1"] * 4 + ["m"] * 4 and arrays["x"]["generic"] is False
    assert arrays["u"]["names"] == ["w_x", "w_y", "w_z", "v_x", "v_y", "v_z"]
    assert arrays["u"]["units"] == ["rad/s"] * 3 + ["m/s"] * 3
    assert arrays["memory"]["generic"] is True and arrays["memory"]["names"] == ["m0"]  # no declaration
    assert "one row fewer than t" in arrays["u"]["doc"] and "one row fewer than t" in arrays["y"]["doc"]
    for key, entry in arrays.items():
        assert "unit" in entry or "units" in entry, key
        assert "doc" in entry and "dtype" in entry, key
        if "." not in key:
            assert tuple(entry["shape"]) == np.shape(getattr(sol, key)), key
    assert meta["components"]["controller"]["kind"] == "hybrid"


def test_a_hand_made_solution_gets_generic_names(tmp_path):
    sol = Solution(
        t=np.arange(3.0),
        j=np.arange(3),
        x=np.zeros((3, 2)),
        error=np.zeros((3, 2)),
        memory=np.zeros((3, 1)),
        u=np.zeros((2, 1)),
        y=np.zeros((2, 2)),
        termination=TerminationCause.T_END,
        period=1.0,
        backend="numpy",
        seed=(1, 2),
    )
    sol.save(tmp_path / "h.npz")
    meta = _meta(tmp_path / "h.npz")["arrays"]
    assert meta["x"]["names"] == ["x0", "x1"] and meta["x"]["generic"] and meta["x"]["units"] == [None, None]
    assert meta["u"]["names"] == ["u0"] and meta["u"]["generic"]
    back = Solution.load(tmp_path / "h.npz")
    assert back.seed == (1, 2) and back.trial_ids is None and back.summary is None
    assert_same_solution(sol, back)


@pytest.mark.parametrize("fmt", FORMATS)
def test_extras_round_trip_and_may_not_shadow_the_solution(tmp_path, fmt):
    sol = simulate(RigidBodyKinematics(), LAW, _poses(()), 0.05, period=0.01, backend="numpy")
    extras = {"h": sol.memory[:, 0], "twist": np.asarray(sol.u), "x_d": np.eye(8)[0], "switches": sol.switches}
    back = _roundtrip(dataclasses.replace(sol, extras=extras), tmp_path, fmt, extras=extras)
    assert not back.extras["h"].flags.writeable
    for bad in ("x", "t", "summary.effort", "trajectory", "not a name"):
        with pytest.raises(ValueError, match="Expected an extra's key to be an identifier"):
            sol.save(tmp_path / f"bad.{fmt}", extras={bad: np.zeros(3)})
    assert not (tmp_path / f"bad.{fmt}").exists()


def test_the_format_follows_the_suffix_or_the_keyword(tmp_path):
    sol = simulate(RigidBodyKinematics(), LAW, _poses(()), 0.05, period=0.01, backend="numpy")
    sol.save(tmp_path / "a.bin", format="parquet")
    assert_same_solution(sol, Solution.load(tmp_path / "a.bin", format="parquet"))
    with pytest.raises(ValueError, match=r"Expected a path ending in \.npz or \.parquet, or none \(npz\)"):
        sol.save(tmp_path / "a.txt")
    assert_same_solution(sol, Solution.load(sol.save(tmp_path / "plain")))  # no suffix: npz
    assert zipfile.is_zipfile(tmp_path / "plain")
    with pytest.raises(ValueError, match=r"Expected format in \('npz', 'parquet'\), got 'csv'"):
        sol.save(tmp_path / "a.npz", format="csv")


def test_another_schema_is_refused_in_one_line(tmp_path):
    sol = simulate(RigidBodyKinematics(), LAW, _poses(()), 0.05, period=0.01, backend="numpy")
    np.savez(tmp_path / "plain.npz", t=np.arange(3.0))
    with pytest.raises(ValueError, match=r"schema None is not one this version reads \(expected 'dqhybrid-solution/1'"):
        Solution.load(tmp_path / "plain.npz")
    path = sol.save(tmp_path / "s.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    doc = json.loads(str(arrays["__dqhybrid__"][()]))
    doc["schema"] = "dqhybrid-solution/99"
    arrays["__dqhybrid__"] = np.array(json.dumps(doc))
    np.savez(tmp_path / "future.npz", **arrays)
    with pytest.raises(ValueError, match=r"schema 'dqhybrid-solution/99' is not one this version reads") as e:
        Solution.load(tmp_path / "future.npz")
    assert "\n" not in str(e.value)
    sol.save(tmp_path / "s.parquet")
    table = pq.read_table(tmp_path / "s.parquet")
    pq.write_table(table.replace_schema_metadata({b"dqhybrid": b'{"schema": "other/1"}'}), tmp_path / "o.parquet")
    with pytest.raises(ValueError, match=r"schema 'other/1' is not one this version reads"):
        Solution.load(tmp_path / "o.parquet")
    pq.write_table(pa.table({"t": [0.0]}), tmp_path / "bare.parquet")
    with pytest.raises(ValueError, match=r"schema None is not one"):
        Solution.load(tmp_path / "bare.parquet")


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_failed_write_leaves_nothing_half_written(tmp_path, monkeypatch, fmt):
    sol = simulate(RigidBodyKinematics(), LAW, _poses(()), 0.05, period=0.01, backend="numpy")
    path = sol.save(tmp_path / f"s.{fmt}")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        f = args[1] if fmt == "parquet" else args[0]
        if hasattr(f, "write"):  # part of a file, then the failure
            f.write(b"PARTIAL")
        else:
            with open(f, "ab") as out:
                out.write(b"PARTIAL")
        raise OSError("disk full")

    if fmt == "npz":
        monkeypatch.setattr(np, "savez_compressed", boom)
    else:
        monkeypatch.setattr(pq, "write_table", boom)
    longer = simulate(RigidBodyKinematics(), LAW, _poses(()), 0.1, period=0.01, backend="numpy")
    with pytest.raises(OSError, match="disk full"):
        longer.save(path)
    with pytest.raises(OSError, match="disk full"):
        longer.save(tmp_path / f"new.{fmt}")
    assert path.read_bytes() == before  # the old file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"s.{fmt}"]  # no temporary, no new file


def test_an_npz_needs_no_pickle(tmp_path):
    sol = simulate(RigidBodyKinematics(), LAW, _poses((2,)), 0.05, period=0.01, seed=1, measurement=EtaGaussian(0.1))
    path = sol.save(tmp_path / "s.npz")
    with np.load(path, allow_pickle=False) as z:
        assert {"t", "j", "x", "error", "memory", "u", "y", "trial_ids", "summary.n_switches"} <= set(z.files)
    assert zipfile.is_zipfile(path)


SMALL = small_scenario(0.5)

READER = """
import json, sys
from pathlib import Path
import numpy as np
import pandas as pd
from dqhybrid.systems import Solution

out = Path(sys.argv[1])
sol = Solution.load(out)
df = pd.read_parquet(out / "trajectory.parquet")
m = json.loads((out / "metrics.json").read_text())
units = m.pop("units")
table = pd.DataFrame({"value": pd.Series(m), "unit": pd.Series(units)})
print(json.dumps({
    "n": len(sol.t), "backend": sol.backend, "termination": sol.termination.name,
    "extras": sorted(sol.extras), "columns": list(df.columns), "rows": len(df),
    "x_e_last": sol.extras["x_e"][-1].tolist(), "df_x_e_last": df.filter(like="x_e.").iloc[-1].tolist(),
    "u_last_is_nan": bool(df["u.w_x"].isna().iloc[-1]), "switches": int(df["switches"].iloc[-1]),
    "n_switches": m["n_switches"], "unit_of_convergence_time": table.loc["convergence_time", "unit"],
    "same_u": bool(np.array_equal(df["u.w_x"].to_numpy()[:-1], sol.u[:, 0])),
    "parquet_same": bool(np.array_equal(Solution.load(out / "trajectory.parquet").x, sol.x)),
}))
"""


def test_a_cli_run_loads_back_and_reads_as_a_table(tmp_path):
    (tmp_path / "small.toml").write_text(SMALL)
    run = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "small.toml", "--out", "o", "--no-figures", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(READER), str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["n"] == r["rows"] == 11 and r["backend"] in ("numpy", "compiled") and r["termination"] == "T_END"
    assert r["extras"] == ["eta_measured", "h", "switches", "twist", "x_e"]
    assert r["x_e_last"] == r["df_x_e_last"] and r["u_last_is_nan"] and r["same_u"] and r["parquet_same"]
    assert r["switches"] == r["n_switches"] and r["unit_of_convergence_time"] == "s"
    assert {"t", "j", "x.eta", "error.mu'_z", "memory.m0", "u.v_z", "y.eta", "h", "twist.w_x"} <= set(r["columns"])
    man = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert {"mujoco", "pin", "pyarrow", "pandas"} <= set(man["versions"])
    assert man["versions"]["mujoco"] is not None and man["versions"]["pin"] is not None
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert set(metrics["units"]) == set(metrics) - {"units"}
    assert metrics["units"]["rotation_travelled"] == "rad" and metrics["units"]["termination"] is None


def test_every_metric_of_a_run_has_a_declared_unit():
    from dqhybrid.experiments.run import METRIC_UNITS, metrics_document, run_scenario
    from dqhybrid.experiments.scenario import loads_scenario

    for save in ("all", "summary"):
        r = run_scenario(loads_scenario(SMALL), save=save)
        missing = set(r.metrics) - set(METRIC_UNITS)
        assert not missing, f"metrics without a unit in METRIC_UNITS: {sorted(missing)}"
        doc = metrics_document(r.metrics)
        assert pd.DataFrame({"value": pd.Series(r.metrics), "unit": pd.Series(doc["units"])}).shape[0] == len(r.metrics)
    with pytest.raises(ValueError, match="Expected no metric named 'units'"):
        metrics_document({"units": 1})


def _bits_equal(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape
    if a.dtype.kind == "f":  # bit for bit: -0.0 and NaN payloads too
        np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64))
    else:
        np.testing.assert_array_equal(a, b)


try:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    from hypothesis.extra.numpy import arrays as hyp_arrays
except ImportError:  # pragma: no cover - hypothesis is a test extra
    given = None


if given is not None:
    _FLOATS = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64)

    @settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(
        shape=st.sampled_from([(), (1,), (3,), (2, 2)]),
        n=st.integers(1, 5),
        fmt=st.sampled_from(FORMATS),
        data=st.data(),
    )
    def test_any_values_round_trip_bit_for_bit(tmp_path, shape, n, fmt, data):
        def arr(*s):
            return data.draw(hyp_arrays(np.float64, s, elements=_FLOATS))

        ids = np.arange(int(np.prod(shape)), dtype=np.int64).reshape(shape)
        summary = Summary(
            n_switches=np.zeros(shape, dtype=np.int64),
            first_switch_time=arr(*shape),
            last_switch_time=arr(*shape),
            final_x=arr(*shape, 2),
            final_memory=arr(*shape),
            convergence_time=arr(*shape),
            effort=arr(*shape),
            rotation_travelled=arr(*shape),
            trial_ids=ids,
        )
        sol = Solution(
            t=np.arange(n, dtype=np.float64),
            j=np.arange(n),
            x=arr(n, *shape, 2),
            error=arr(n, *shape, 3),
            memory=arr(n, *shape, 1),
            u=arr(n - 1, *shape, 6),
            y=arr(n - 1, *shape, 3),
            termination=TerminationCause.NONFINITE,
            period=0.5,
            backend="compiled",
            seed=[1, 2, 3],
            trial_ids=ids,
            summary=summary,
            note="a note",
        )
        back = Solution.load(sol.save(tmp_path / f"any.{fmt}"))
        for k in ("t", "j", "x", "error", "memory", "u", "y", "trial_ids"):
            _bits_equal(getattr(sol, k), getattr(back, k))
        for f in dataclasses.fields(Summary):
            if getattr(summary, f.name) is not None:
                _bits_equal(getattr(summary, f.name), getattr(back.summary, f.name))
        assert back.summary.v_increases is None and back.seed == [1, 2, 3]
        assert (back.termination, back.period, back.backend, back.note) == (
            TerminationCause.NONFINITE,
            0.5,
            "compiled",
            "a note",
        )


@pytest.mark.parametrize("fmt", FORMATS)
def test_negative_zero_and_nan_payloads_survive(tmp_path, fmt):
    odd = np.array([-0.0, np.inf, -np.inf, 5e-324]).tolist() + [
        np.frombuffer(b"\x01\x00\x00\x00\x00\x00\xf8\xff", "<f8")[0]
    ]
    sol = simulate(RigidBodyKinematics(), LAW, _poses((5,)), 0.02, period=0.01, seed=1, measurement=EtaGaussian(0.1))
    x = np.array(sol.x)
    x[0, :, 0] = odd
    s = sol.summary
    weird = dataclasses.replace(sol, x=x, summary=dataclasses.replace(s, effort=np.array(odd)))
    back = Solution.load(weird.save(tmp_path / f"w.{fmt}"))
    _bits_equal(back.x, x)
    _bits_equal(back.summary.effort, np.array(odd))
