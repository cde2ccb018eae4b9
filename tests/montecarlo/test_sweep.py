"""Sweep files, backends, resume and summaries (dqhybrid.montecarlo.sweep, dqhybrid sweep)."""

import json

import numpy as np
import pytest
from helpers import SMALL_SWEEP

from dqhybrid.cli.main import main
from dqhybrid.montecarlo import sweep as S

SWEEP = SMALL_SWEEP


@pytest.fixture
def spec():
    return S.parse_sweep(SWEEP, source="t.toml")


def _frame(out):
    return S.read_results(out).to_pandas()


@pytest.fixture
def reference(spec, tmp_path):
    S.run_sweep(spec, tmp_path / "ref")
    return _frame(tmp_path / "ref")


def test_grid_expansion_and_table(spec, reference):
    assert spec.n_cells == 4
    assert S.cell_parameters(spec, 3)["controller.delta"] == 0.4
    assert S.cell_parameters(spec, 3)["noise.std"] == 0.3
    assert len(reference) == 24
    assert sorted(set(zip(reference["cell"], reference["trial"]))) == [(c, t) for c in range(4) for t in range(6)]
    # common random numbers: the same trial starts from the same pose in every cell
    eta0 = reference.pivot(index="trial", columns="cell", values="eta0").to_numpy()
    assert np.all(eta0 == eta0[:, :1])
    assert reference[reference["noise.std"] == 0.3]["n_switches"].sum() > 0


@pytest.mark.parametrize("backend,workers,chunk", [("local", None, 1), ("processes", 1, 4), ("processes", 2, 5)])
def test_backends_workers_and_chunks_give_identical_results(spec, reference, tmp_path, backend, workers, chunk):
    S.run_sweep(spec, tmp_path / "o", backend=backend, workers=workers, chunk_trials=chunk)
    got = _frame(tmp_path / "o")
    assert got.equals(reference)


def test_dask_loopback_gives_identical_results(spec, reference, tmp_path):
    pytest.importorskip("distributed")
    S.run_sweep(spec, tmp_path / "o", backend="dask", workers=2, chunk_trials=3)
    assert _frame(tmp_path / "o").equals(reference)


def test_counter_noise_source(spec, reference, tmp_path):
    from dqhybrid.control import EtaGaussian, HybridHysteresis
    from dqhybrid.montecarlo import run_batch

    cspec = S.parse_sweep(SWEEP.replace("seed = 7", 'seed = 7\nnoise_source = "counter"'), source="c.toml")
    assert cspec.noise_source == "counter" and spec.noise_source == "pcg64"
    assert cspec.digest != spec.digest  # a different sweep: --resume must not mix them
    S.run_sweep(cspec, tmp_path / "c", backend="processes", workers=2, chunk_trials=5)
    got = _frame(tmp_path / "c")
    S.run_sweep(cspec, tmp_path / "c1", chunk_trials=2)
    assert _frame(tmp_path / "c1").equals(got)  # bit-identical however it is split
    # the noisy cells differ from the pcg64 sweep's (another stream), the noise-free ones do not
    noisy = got["noise.std"] > 0
    assert not got[noisy]["final_x0"].equals(reference[noisy]["final_x0"])
    assert got[~noisy]["final_x0"].equals(reference[~noisy]["final_x0"])
    # and a cell is run_batch on the counter stream with the cell's parameters
    c3 = got[got["cell"] == 3].sort_values("trial")
    x0 = S._initial_states(cspec, 7, np.arange(6))
    ref = run_batch(
        HybridHysteresis(1.0, 1.0, 0.4),
        EtaGaussian(0.3),
        x0,
        0.4,
        0.02,
        seed=7,
        trial_ids=np.arange(6),
        noise_source="counter",
    )
    np.testing.assert_array_equal(c3["n_switches"].to_numpy(), ref.n_switches)
    np.testing.assert_array_equal(c3["final_x0"].to_numpy(), ref.final_x[:, 0])


def test_killed_sweep_resumes_without_losing_or_duplicating_trials(spec, reference, tmp_path):
    out = tmp_path / "o"
    done = []

    def kill_after_three(cell, start, stop):
        done.append((cell, start))
        if len(done) == 3:
            raise KeyboardInterrupt("simulated kill")

    with pytest.raises(KeyboardInterrupt, match="simulated kill"):
        S.run_sweep(spec, out, on_chunk_done=kill_after_three)
    assert len(list((out / "chunks").glob("*.parquet"))) == 3
    (out / "chunks" / ".leftover.parquet.123.tmp").write_bytes(b"partial")  # a torn write is ignored
    with pytest.raises(FileExistsError, match="resume"):
        S.run_sweep(spec, out)
    rerun = []
    S.run_sweep(spec, out, resume=True, on_chunk_done=lambda c, s, e: rerun.append((c, s)))
    assert len(rerun) == 8 - 3 and not set(rerun) & set(done)
    got = _frame(out)
    assert not got.duplicated(["cell", "trial"]).any()
    assert got.equals(reference)


def test_resume_refuses_a_different_sweep(spec, tmp_path):
    S.run_sweep(spec, tmp_path / "o")
    other = S.parse_sweep(SWEEP.replace("seed = 7", "seed = 8"), source="t.toml")
    with pytest.raises(ValueError, match="different sweep"):
        S.run_sweep(other, tmp_path / "o", resume=True)


def test_summary(spec, tmp_path):
    summary = S.run_sweep(spec, tmp_path / "o")
    assert len(summary) == 4
    for col in (
        "switches_mean",
        "switches_ci_low",
        "switches_ci_high",
        "p_chattering",
        "convergence_time_q50",
        "fraction_nearer",
        "fraction_converged",
    ):
        assert col in summary
    assert np.all(summary["switches_ci_low"] <= summary["switches_mean"])
    df = _frame(tmp_path / "o")
    cell3 = df[df["cell"] == 3]
    assert summary.loc[3, "switches_mean"] == pytest.approx(cell3["n_switches"].mean())
    assert summary.loc[3, "p_chattering"] == pytest.approx((cell3["n_switches"] >= 2).mean())
    assert (tmp_path / "o" / "summary.csv").exists() and (tmp_path / "o" / "summary.parquet").exists()


def test_summary_bounds_stay_in_the_support_and_nearer_is_undefined_without_convergence(spec, tmp_path):
    import math

    import pandas as pd
    import pyarrow as pa

    nan = math.nan
    table = pa.table(
        {  # cell 0: one switch in four trials (the t interval reaches below 0), nothing converged
            "cell": [0] * 4 + [1] * 4,
            "n_switches": [0, 0, 0, 1, 2, 2, 3, 2],
            "convergence_time": [nan] * 4 + [1.0, 2.0, 1.5, 3.0],
            "reached_nearer": [False] * 4 + [True, True, False, True],
            "v_increases": [0] * 8,
        }
    )
    s = S.summarize(table, spec)
    assert s.loc[0, "switches_ci_low"] == 0.0 < s.loc[0, "switches_mean"]  # unclipped: about -0.55
    assert s.loc[1, "switches_ci_low"] > 0.0
    assert (s["p_chattering_ci_low"] >= 0).all() and (s["p_chattering_ci_high"] <= 1).all()
    assert s["n_converged"].tolist() == [0, 4] and s.loc[0, "fraction_converged"] == 0.0
    assert math.isnan(s.loc[0, "fraction_nearer"]) and s.loc[1, "fraction_nearer"] == 0.75
    s.to_csv(tmp_path / "s.csv", index=False, na_rep="null")  # as run_sweep writes it
    assert pd.read_csv(tmp_path / "s.csv")["fraction_nearer"].isna().tolist() == [True, False]


def test_summary_csv_writes_undefined_values_as_null(spec, tmp_path):
    summary = S.run_sweep(spec, tmp_path / "o")
    text = (tmp_path / "o" / "summary.csv").read_text()
    header = text.splitlines()[0].split(",")
    assert "n_converged" in header and "nan" not in text.lower().replace("null", "")
    assert summary["n_converged"].tolist() == [
        round(f * t) for f, t in zip(summary["fraction_converged"], summary["trials"])
    ]


def test_cli_sweep_writes_results_and_heatmaps(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SWEEP + "period = [0.02, 0.04]\n")
    out = tmp_path / "o"
    assert main(["sweep", str(f), "--out", str(out), "--quiet"]) == 0
    assert len(list(out.glob("heatmap_*.png"))) == 2
    assert json.loads((out / "sweep.json").read_text())["chunk_trials"] == 4
    assert main(["sweep", str(f), "--out", str(out), "--quiet"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["sweep", str(f), "--out", str(out), "--quiet", "--resume"]) == 0


BAD = [
    ("seed = 1\ntrials = \n", r"bad\.toml:2: malformed TOML"),
    (SWEEP.replace("chattering_threshold", "colour = 1\nchattering_threshold"), r"bad\.toml: colour = 1: unknown key"),
    (SWEEP.replace("delta = 0.3", "delta = 1.5"), r"base\.controller\.delta = 1\.5: expected a number in \(0, 1\)"),
    (SWEEP.replace("[0.1, 0.4]", "[0.1, 0.0]"), r"grid\.controller\.delta = 0\.0: expected a number in \(0, 1\)"),
    (SWEEP.replace("k1 = 1.0", "k1 = -2.0"), r"base\.controller\.k1 = -2\.0: expected a gain > 0"),
    (SWEEP.replace("period = 0.02", "period = 0"), r"base\.period = 0: expected period > 0"),
    (SWEEP.replace("horizon = 0.4", "horizon = -1.0"), r"base\.horizon = -1\.0: expected horizon > 0"),
    (SWEEP.replace("std = 0.1", "std = -0.1"), r"base\.noise\.std = -0\.1: expected a number >= 0"),
    (SWEEP.replace("[0.0, 0.3]", "[0.0, nan]"), r"grid\.noise\.std = nan: expected a finite number"),
    (SWEEP.replace("std = 0.1", 'std = "big"'), r"base\.noise\.std = 'big': expected a number"),
    (SWEEP.replace('"hybrid"', '"pid"'), r"base\.controller\.kind = 'pid': allowed: hybrid"),
    (SWEEP.replace('"eta_gaussian"', '"pink"'), r"base\.noise\.kind = 'pink': allowed: none, eta_gaussian"),
    (SWEEP.replace('"noise.std"', '"noise.tau"'), r"grid\.noise\.tau = .*unknown key; allowed: period"),
    (SWEEP.replace("trials = 6", "trials = 0"), r"trials = 0: expected an integer >= 1"),
    (
        SWEEP.replace("seed = 7", 'seed = 7\nnoise_source = "philox"'),
        r"noise_source = 'philox': allowed: pcg64, counter",
    ),
    (
        SWEEP.replace("translation_scale = 0.5", "translation_scale = 0.5, spread = 2"),
        r"base\.initial\.spread = 2: unknown key",
    ),
    (
        SWEEP.replace('{ kind = "uniform_random", translation_scale = 0.5 }', '{ kind = "fixed", pose = [1, 0, 0] }'),
        r"base\.initial\.pose = \[1, 0, 0\]: expected a list of 8",
    ),
    (
        SWEEP.replace(
            '{ kind = "uniform_random", translation_scale = 0.5 }',
            '{ kind = "fixed", pose = [2, 0, 0, 0, 0, 0, 0, 0] }',
        ),
        r"expected a unit dual quaternion",
    ),
]


@pytest.mark.parametrize("text,match", BAD)
def test_bad_sweep_files_get_one_line_errors(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(S.SweepError, match=match):
        S.load_sweep(f)


def test_cli_reports_bad_files_as_exit_2_one_line(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(SWEEP.replace("delta = 0.3", "delta = 1.5"))
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.toml" in err and "delta" in err
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_shipped_sweep_files_are_valid():
    from importlib import resources

    files = sorted(
        p for p in resources.files("dqhybrid.montecarlo").joinpath("sweeps").iterdir() if p.name.endswith(".toml")
    )
    assert files
    for p in files:
        assert S.parse_sweep(p.read_text(), source=p.name).n_cells >= 2


def test_a_sweep_refuses_a_model_without_a_compiled_kernel(tmp_path):
    # sweeps run on the compiled backend: a registered model without kernels is not offered
    from dataclasses import dataclass
    from typing import ClassVar

    from dqhybrid.control import MEASUREMENTS, MeasurementModel

    @MEASUREMENTS.register
    @dataclass(frozen=True)
    class NumpyOnly(MeasurementModel):
        kind: ClassVar[str] = "numpy_only"

        def measure(self, t, x, z=None, state=None, dt=None):
            return x, state

    try:
        f = tmp_path / "bad.toml"
        f.write_text(
            SWEEP.replace('"eta_gaussian", std = 0.1', '"numpy_only"').replace('"noise.std" = [0.0, 0.3]\n', "")
        )
        with pytest.raises(S.SweepError, match=r"base\.noise\.kind = 'numpy_only': allowed: none, eta_gaussian"):
            S.load_sweep(f)
    finally:
        MEASUREMENTS.unregister("numpy_only")
