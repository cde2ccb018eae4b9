"""``dqhybrid sweep`` under user mistakes: absurd sizes, unusable --out, unreachable schedulers, Ctrl-C.

Each CLI case runs ``python -m dqhybrid sweep ...`` in a subprocess: exit
status 2 and exactly one line on stderr, ``dqhybrid sweep: error: ...``.
"""

import itertools
import os
import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from dqhybrid.montecarlo import sweep as S

SRC = str(Path(S.__file__).resolve().parents[3])  # src/ (S is src/dqhybrid/montecarlo/sweep/__init__.py)

SWEEP = """\
seed = 7
trials = 6
chunk_trials = 4

[base]
controller = { kind = "hybrid", k1 = 1.0, k2 = 1.0, delta = 0.3 }
noise = { kind = "eta_gaussian", std = 0.1 }
period = 0.02
horizon = 0.4
initial = { kind = "uniform_random", translation_scale = 0.5 }

[grid]
"controller.delta" = [0.1, 0.4]
"noise.std" = [0.0, 0.3]
"""


def cli(*args, timeout=120, cwd=None):
    """``python -m dqhybrid sweep ARGS`` (this checkout first on the path): the completed process."""
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run(
        [sys.executable, "-m", "dqhybrid", "sweep", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        cwd=cwd,
    )


def assert_one_line_error(p, *fragments):
    assert p.returncode == 2, p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("dqhybrid sweep: error: "), lines[0]
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


# ---------------------------------------------------------------------------
# 1. absurd sizes are refused up front
# ---------------------------------------------------------------------------

ABSURD = [
    # (replacements, key and value, limit, its name)
    ([("trials = 6", "trials = 1000000000000")], "trials = 1000000000000", "1e+09", "MAX_TRIALS"),
    ([("horizon = 0.4", "horizon = 1e12")], "base.horizon = 1000000000000.0", "1e+09", "MAX_STEPS_PER_TRIAL"),
    ([("period = 0.02", "period = 1e-300")], "base.period = 1e-300", "1e+09", "MAX_STEPS_PER_TRIAL"),
    (
        [('"noise.std" = [0.0, 0.3]', '"noise.std" = [0.0, 0.3]\nperiod = [0.02, 1e-300]')],
        "grid.period = 1e-300",
        "1e+09",
        "MAX_STEPS_PER_TRIAL",
    ),
    (
        [("trials = 6", "trials = 1000000000"), ("horizon = 0.4", "horizon = 1000.0")],
        "trials = 1000000000",
        "1e+13",
        "MAX_TRAJ_STEPS",
    ),
    (
        [("trials = 6", "trials = 300000"), ("chunk_trials = 4", "chunk_trials = 1")],
        "chunk_trials = 1",
        "1e+06",
        "MAX_CHUNKS",
    ),
]


def _apply(replacements):
    text = SWEEP
    for old, new in replacements:
        assert old in text
        text = text.replace(old, new, 1)
    return text


@pytest.mark.parametrize("replacements,key,limit,name", ABSURD)
def test_absurd_sizes_are_refused_naming_key_value_limit_and_work(replacements, key, limit, name):
    with pytest.raises(S.SweepError) as info:
        S.parse_sweep(_apply(replacements), source="big.toml")
    msg = str(info.value)
    assert msg.startswith("big.toml: ") and "\n" not in msg
    assert key in msg and limit in msg and name in msg
    assert "trajectory-steps" in msg or "chunks" in msg  # the estimated work


def test_a_grid_of_too_many_cells_is_refused_without_enumerating_it():
    text = SWEEP.replace(
        '"noise.std" = [0.0, 0.3]',
        '"noise.std" = [' + ", ".join(["0.1"] * 2000) + ']\n"controller.k1" = [' + ", ".join(["1.0"] * 1000) + "]",
    )
    with pytest.raises(S.SweepError, match=r"grid = .*4e\+06 cells, more than the limit of 1e\+06 \(MAX_CHUNKS"):
        S.parse_sweep(text, source="big.toml")


def test_the_limits_themselves_are_allowed():
    # exactly MAX_STEPS_PER_TRIAL samples in the one cell: accepted (the limits are inclusive)
    text = SWEEP.replace("period = 0.02", "period = 1.0").replace("horizon = 0.4", "horizon = 1e9")
    spec = S.parse_sweep(text[: text.index("[grid]")], source="edge.toml")
    assert S._steps(spec.base["period"], spec.base["horizon"]) == S.MAX_STEPS_PER_TRIAL


def test_chunk_plan_checks_the_count_before_building_the_list():
    text = SWEEP.replace("trials = 6", "trials = 1000000000").replace("horizon = 0.4", "horizon = 0.02")
    text = text[: text.index("[grid]")].replace("chunk_trials = 4", "chunk_trials = 100000000")
    spec = S.parse_sweep(text, source="one.toml")  # 1e9 trials of one sample: 1e9 trajectory-steps, 10 chunks
    assert len(S.chunk_plan(spec)) == 10
    tracemalloc.start()
    try:
        with pytest.raises(S.SweepError, match=r"chunk_trials = 1: 1e\+09 chunks .* limit of 1e\+06 \(MAX_CHUNKS\)"):
            S.chunk_plan(spec, chunk_trials=1)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000  # no list of 1e9 chunks was built first


def test_cell_parameters_follow_the_grid_product_order():
    text = SWEEP.replace('"noise.std" = [0.0, 0.3]', '"noise.std" = [0.0, 0.3, 0.5]\nperiod = [0.02, 0.04]')
    spec = S.parse_sweep(text, source="g.toml")
    combos = list(itertools.product(*[v for _, v in spec.grid]))
    assert spec.n_cells == len(combos) == 12
    for c, combo in enumerate(combos):
        p = S.cell_parameters(spec, c)
        assert tuple(p[k] for k, _ in spec.grid) == combo
    with pytest.raises(ValueError, match=r"cell_index in \[0, 12\)"):
        S.cell_parameters(spec, 12)


@pytest.mark.parametrize("replacements,key,limit,name", ABSURD[:3])
def test_cli_refuses_absurd_sizes_in_one_line(tmp_path, replacements, key, limit, name):
    f = tmp_path / "big.toml"
    f.write_text(_apply(replacements))
    out = tmp_path / "o"
    assert_one_line_error(cli(f, "--out", out, "--quiet"), key, limit, name)
    assert not out.exists()  # refused before anything was written


def test_cli_refuses_a_chunk_trials_override_giving_too_many_chunks(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(SWEEP.replace("trials = 6", "trials = 1000000").replace("horizon = 0.4", "horizon = 0.02"))
    out = tmp_path / "o"
    assert_one_line_error(cli(f, "--out", out, "--chunk-trials", "1", "--quiet"), "chunk_trials = 1", "MAX_CHUNKS")
    assert not out.exists()


# ---------------------------------------------------------------------------
# 2, 3. --out must be able to take the results, checked before anything runs
# ---------------------------------------------------------------------------


@pytest.fixture
def spec():
    return S.parse_sweep(SWEEP, source="t.toml")


def _never(cell, start, stop):
    raise AssertionError("a chunk was simulated")


def _snapshot(d):
    return {p.relative_to(d): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_out_that_is_a_file_is_refused(spec, tmp_path):
    f = tmp_path / "results"
    f.write_text("mine")
    with pytest.raises(S.OutDirError, match=r"results: it is a file, not a directory$"):
        S.run_sweep(spec, f, on_chunk_done=_never)
    with pytest.raises(S.OutDirError, match=r"results/sub/deeper: .*results is a file, not a directory$"):
        S.run_sweep(spec, f / "sub" / "deeper", on_chunk_done=_never)
    assert f.read_text() == "mine"


@pytest.mark.parametrize("where", ["/proc/dqhybrid-sweep-test", "/sys/dqhybrid-sweep-test"])
def test_out_under_a_pseudo_filesystem_is_refused(spec, where):
    with pytest.raises(S.OutDirError, match=r"under /(proc|sys), a kernel pseudo-filesystem"):
        S.run_sweep(spec, where, on_chunk_done=_never)
    assert not Path(where).exists()


def test_an_unwritable_out_is_refused_by_the_probe(spec, tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(S.tempfile, "mkstemp", refuse)
    with pytest.raises(S.OutDirError, match=r"o/new: cannot create files in .* \(Permission denied\)$"):
        S.run_sweep(spec, tmp_path / "o" / "new", on_chunk_done=_never)
    assert not (tmp_path / "o").exists()


def test_the_probe_leaves_nothing_behind(spec, tmp_path):
    S.run_sweep(spec, tmp_path / "o", chunk_trials=6)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "chunks",
        "summary.csv",
        "summary.parquet",
        "sweep.json",
    ]


def test_a_non_empty_folder_that_is_not_a_sweep_is_refused_and_left_untouched(spec, tmp_path):
    d = tmp_path / "thesis"
    (d / "figs").mkdir(parents=True)
    (d / "notes.txt").write_text("do not lose")
    (d / "figs" / "a.png").write_bytes(b"\x89PNG")
    before, mtime = _snapshot(d), d.stat().st_mtime_ns
    for resume in (False, True):
        with pytest.raises(S.OutDirError, match=r"thesis: it is a non-empty directory without a sweep\.json"):
            S.run_sweep(spec, d, resume=resume, on_chunk_done=_never)
    assert _snapshot(d) == before and d.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in d.iterdir()) == ["figs", "notes.txt"]


def test_an_empty_existing_folder_is_fine(spec, tmp_path):
    d = tmp_path / "empty"
    d.mkdir()
    S.run_sweep(spec, d)
    assert (d / "sweep.json").is_file() and len(list((d / "chunks").glob("*.parquet"))) == 8


def test_cli_out_mistakes_are_one_line_errors(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(SWEEP)
    a_file = tmp_path / "results.txt"
    a_file.write_text("mine")
    assert_one_line_error(cli(f, "--out", a_file, "--quiet"), "results.txt: it is a file, not a directory")
    assert_one_line_error(cli(f, "--out", a_file / "o", "--quiet"), "is a file, not a directory")
    assert_one_line_error(cli(f, "--out", "/proc/dqhybrid-sweep-test", "--quiet"), "under /proc")
    assert_one_line_error(cli(f, "--out", "/sys/dqhybrid-sweep-test", "--quiet"), "under /sys")
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    assert_one_line_error(cli(f, "--out", other, "--quiet"), "non-empty directory without a sweep.json")
    assert_one_line_error(cli(f, "--out", other, "--quiet", "--resume"), "non-empty directory without a sweep.json")
    assert sorted(p.name for p in other.iterdir()) == ["keep.txt"] and a_file.read_text() == "mine"
    # an existing sweep without --resume is still refused, and resumes with it
    out = tmp_path / "o"
    assert cli(f, "--out", out, "--quiet", "--no-plots").returncode == 0
    assert_one_line_error(cli(f, "--out", out, "--quiet"), "already holds sweep results", "--resume")
    assert cli(f, "--out", out, "--quiet", "--no-plots", "--resume").returncode == 0


# ---------------------------------------------------------------------------
# 4. the summary and the manifest are replaced atomically
# ---------------------------------------------------------------------------


def test_replace_atomic_keeps_the_old_file_when_the_write_fails(tmp_path):
    target = tmp_path / "summary.csv"
    target.write_text("old,complete\n")

    def torn(tmp):
        tmp.write_text("new,hal")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        S._replace_atomic(target, torn)
    assert target.read_text() == "old,complete\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv"]  # the temporary file is gone
    S._replace_atomic(target, lambda tmp: tmp.write_text("new,complete\n"))
    assert target.read_text() == "new,complete\n"


@pytest.mark.parametrize("method", ["to_csv", "to_parquet"])
def test_a_summary_write_killed_half_way_leaves_the_previous_summary(spec, tmp_path, monkeypatch, method):
    import pandas as pd

    out = tmp_path / "o"
    S.run_sweep(spec, out)
    before = _snapshot(out)
    real = getattr(pd.DataFrame, method)

    def half_then_killed(self, path, *args, **kwargs):
        real(self, path, *args, **kwargs)
        Path(path).write_bytes(Path(path).read_bytes()[:20])  # a torn file
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, method, half_then_killed)
    with pytest.raises(KeyboardInterrupt):
        S.run_sweep(spec, out, resume=True)
    assert _snapshot(out) == before  # summary.csv, summary.parquet, sweep.json and the chunks as they were
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


def test_the_manifest_is_written_atomically(spec, tmp_path, monkeypatch):
    out = tmp_path / "o"
    S.run_sweep(spec, out)
    before = (out / "sweep.json").read_bytes()
    real = Path.write_text

    def torn(self, text, *args, **kwargs):
        real(self, text[:5], *args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(Path, "write_text", torn)
    with pytest.raises(KeyboardInterrupt):
        S.run_sweep(spec, out, resume=True)
    monkeypatch.undo()
    assert (out / "sweep.json").read_bytes() == before
    S.run_sweep(spec, out, resume=True)  # still a sweep that resumes


# ---------------------------------------------------------------------------
# 5. an unreachable scheduler is a one-line error after a stated timeout
# ---------------------------------------------------------------------------


def test_an_unreachable_scheduler_is_refused_before_anything_is_written(spec, tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(S, "SCHEDULER_TIMEOUT_S", 0.5)
    out = tmp_path / "o"
    with pytest.raises(
        S.SchedulerError,
        match=r"^cannot reach the Dask scheduler at tcp://127\.0\.0\.1:1 within 0\.5 s "
        r"\(SCHEDULER_TIMEOUT_S\): .*tcp://127\.0\.0\.1:1",
    ):
        S.run_sweep(spec, out, backend="dask", scheduler="tcp://127.0.0.1:1", on_chunk_done=_never)
    with pytest.raises(S.SchedulerError, match=r"^--scheduler no-port: not a scheduler address"):
        S.run_sweep(spec, out, backend="dask", scheduler="no-port", on_chunk_done=_never)
    assert not out.exists()


def test_a_reachable_scheduler_runs_the_sweep(spec, tmp_path):
    pytest.importorskip("distributed")
    from dask.distributed import LocalCluster

    S.run_sweep(spec, tmp_path / "ref")
    with LocalCluster(n_workers=1, processes=False, threads_per_worker=1, dashboard_address=None) as cluster:
        S.run_sweep(spec, tmp_path / "o", backend="dask", scheduler=cluster.scheduler_address, chunk_trials=4)
    assert S.read_results(tmp_path / "o").to_pandas().equals(S.read_results(tmp_path / "ref").to_pandas())


def test_cli_unreachable_scheduler_is_one_line_after_the_stated_timeout(tmp_path):
    pytest.importorskip("distributed")
    from dqhybrid.cli.main import build_parser

    f = tmp_path / "s.toml"
    f.write_text(SWEEP)
    out = tmp_path / "o"
    line = assert_one_line_error(
        cli(f, "--out", out, "--backend", "dask", "--scheduler", "tcp://127.0.0.1:1"),
        "tcp://127.0.0.1:1",
        f"within {S.SCHEDULER_TIMEOUT_S:g} s",
    )
    assert "Traceback" not in line and not out.exists()
    assert_one_line_error(cli(f, "--out", out, "--backend", "dask", "--scheduler", "no-port"), "no-port")
    # the --scheduler help states the timeout
    sweep_help = build_parser()._subparsers._group_actions[0].choices["sweep"].format_help()
    assert f"within {S.SCHEDULER_TIMEOUT_S:g} s" in " ".join(sweep_help.split())


# ---------------------------------------------------------------------------
# 6. Ctrl-C during a Dask sweep: one line, valid chunks, and --resume finishes it
# ---------------------------------------------------------------------------

LONG = (
    SWEEP.replace("trials = 6", "trials = 48")
    .replace("chunk_trials = 4", "chunk_trials = 4")
    .replace("horizon = 0.4", "horizon = 40.0")
    .replace("period = 0.02", "period = 0.002")
)


def test_ctrl_c_during_a_dask_sweep_prints_one_line_and_resume_finishes_it(tmp_path):
    pytest.importorskip("distributed")
    import signal
    import time

    f = tmp_path / "long.toml"
    f.write_text(LONG)
    out = tmp_path / "o"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    # a session of its own, and SIGINT to the whole group: what a terminal's Ctrl-C does
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dqhybrid",
            "sweep",
            str(f),
            "--out",
            str(out),
            "--backend",
            "dask",
            "--workers",
            "2",
            "--quiet",
            "--no-plots",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        while not list((out / "chunks").glob("*.parquet")) and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.02)
        assert p.poll() is None, "the sweep ended before it could be interrupted"
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 2, err
    assert err.strip().splitlines()[-1] == "dqhybrid sweep: interrupted"
    written = sorted((out / "chunks").glob("*.parquet"))
    n_chunks = 4 * 12
    assert 1 <= len(written) < n_chunks  # interrupted part way
    import pyarrow.parquet as pq

    for w in written:  # every chunk on disk is whole
        assert pq.read_table(w).num_rows == 4
    assert not (out / "summary.csv").exists()
    spec = S.parse_sweep(LONG, source=str(f))
    S.run_sweep(spec, out, resume=True)  # (the local backend: the results do not depend on it)
    S.run_sweep(spec, tmp_path / "whole")
    assert S.read_results(out).to_pandas().equals(S.read_results(tmp_path / "whole").to_pandas())
    import pandas as pd

    pd.testing.assert_frame_equal(pd.read_csv(out / "summary.csv"), pd.read_csv(tmp_path / "whole" / "summary.csv"))


# ---------------------------------------------------------------------------
# 7. what surrounds the kernel: initial poses, chunk sizes, the summary
# ---------------------------------------------------------------------------


def test_initial_poses_depend_only_on_seed_and_trial():
    import numpy as np

    from dqhybrid.algebra import is_unit
    from dqhybrid.montecarlo.initial import random_poses

    ids = np.arange(1000)
    x = random_poses(7, ids, 0.5)
    assert x.shape == (1000, 8) and bool(np.all(is_unit(x, atol=1e-12)))
    np.testing.assert_array_equal(np.concatenate([random_poses(7, ids[:3], 0.5), random_poses(7, ids[3:], 0.5)]), x)
    np.testing.assert_array_equal(random_poses(7, ids[::-1], 0.5), x[::-1])
    np.testing.assert_array_equal(random_poses(7, [999, 5], 0.5), x[[999, 5]])
    assert not np.any(np.all(random_poses(8, ids, 0.5) == x, axis=1))  # another seed, other poses
    with pytest.raises(ValueError, match="trial ids >= 0"):
        random_poses(7, [-1])


def test_initial_poses_are_the_documented_counter_stream_numbers():
    import numpy as np

    from dqhybrid.algebra import from_rotation_translation
    from dqhybrid.montecarlo.initial import initial_key, random_poses
    from dqhybrid.streams.counter import random_bits, standard_normals, uniform_open

    ids = np.arange(0, 40_000, 7)
    k0, k1 = initial_key(2017)
    words = np.random.SeedSequence(2017, spawn_key=(0x696E6974, 0)).generate_state(2, np.uint32)
    assert (int(k0), int(k1)) == (int(words[0]), int(words[1]))
    n = ids.astype(np.uint64)[:, None] * np.uint64(8)
    q = standard_normals(k0, k1, n + np.arange(4, dtype=np.uint64))
    u = uniform_open(random_bits(k0, k1, n + np.arange(4, 7, dtype=np.uint64), np.uint64(0)))
    ref = from_rotation_translation(q / np.linalg.norm(q, axis=-1, keepdims=True), 2.0 * (2.0 * u - 1.0))
    np.testing.assert_allclose(random_poses(2017, ids, 2.0), ref, rtol=0, atol=1e-15)


def test_initial_poses_are_uniform_rotations_and_translations():
    import numpy as np

    from dqhybrid.algebra import translation
    from dqhybrid.montecarlo.initial import random_poses

    x = random_poses(3, np.arange(40_000), 2.0)
    r = x[:, :4]
    assert np.all(np.abs(r.mean(axis=0)) < 0.015)  # Haar on S^3: E[q] = 0, E[q_i^2] = 1/4
    np.testing.assert_allclose((r * r).mean(axis=0), 0.25, atol=0.006)
    p = translation(x)
    assert p.min() > -2.0 and p.max() < 2.0
    assert np.all(np.abs(p.mean(axis=0)) < 0.04)
    np.testing.assert_allclose(p.var(axis=0), 4.0 / 3.0, rtol=0.03)  # uniform on (-2, 2)


def test_sweep_initial_states_are_those_poses(spec):
    import numpy as np

    from dqhybrid.montecarlo.initial import random_poses

    np.testing.assert_array_equal(S._initial_states(spec, 7, np.arange(6)), random_poses(7, np.arange(6), 0.5))


WORK = (
    SWEEP.replace("chunk_trials = 4\n", "")
    .replace("horizon = 0.4", "horizon = 10.0")
    .replace('"noise.std" = [0.0, 0.3]', '"noise.std" = [0.0, 0.3]\nperiod = [0.01, 0.05]')
)


def test_default_chunks_are_sized_by_work_and_an_explicit_chunk_trials_wins():
    spec = S.parse_sweep(WORK.replace("trials = 6", "trials = 40000"), source="w.toml")
    assert spec.chunk_trials is None
    big = -(-S.CHUNK_TRAJ_STEPS // 1000)  # period 0.01: 1000 samples per trial
    assert S.chunk_size(spec, 1000) == big and S.chunk_size(spec, 200) == 40000  # (capped at the cell's trials)
    assert S.chunk_size(spec, 10**8) == S.MIN_CHUNK_TRIALS
    plan = S.chunk_plan(spec)
    for c in range(spec.n_cells):
        mine = [(a, b) for cc, a, b in plan if cc == c]
        steps = S._steps(S.cell_parameters(spec, c)["period"], 10.0)
        size = big if steps == 1000 else 40000
        assert mine == [(a, min(a + size, 40000)) for a in range(0, 40000, size)]
    assert len(plan) == S._count_chunks(spec, None) == 4 * 3 + 4 * 1
    assert S.chunk_size(spec, 1000, chunk_trials=10) == 10 and len(S.chunk_plan(spec, chunk_trials=10000)) == 8 * 4
    explicit = S.parse_sweep(WORK.replace("seed = 7", "seed = 7\nchunk_trials = 3"), source="w.toml")
    assert {b - a for _, a, b in S.chunk_plan(explicit)} == {3}


def test_the_shipped_maps_run_one_chunk_per_cell():
    from importlib import resources

    for name in ("hysteresis_map.toml", "discontinuous_map.toml"):
        path = resources.files("dqhybrid.montecarlo").joinpath("sweeps", name)
        spec = S.parse_sweep(path.read_text(), source=name)
        assert spec.chunk_trials is None
        assert [(c, 0, spec.trials) for c in range(spec.n_cells)] == S.chunk_plan(spec)


def test_the_manifest_records_the_chunking_and_resume_keeps_it(tmp_path):
    import json

    spec = S.parse_sweep(WORK.replace("horizon = 10.0", "horizon = 0.2"), source="w.toml")
    out = tmp_path / "o"
    S.run_sweep(spec, out)
    m = json.loads((out / "sweep.json").read_text())
    assert m["chunk_trials"] == "auto" and m["chunk_traj_steps"] == S.CHUNK_TRAJ_STEPS
    assert m["min_chunk_trials"] == S.MIN_CHUNK_TRIALS
    S.run_sweep(spec, out, resume=True)
    with pytest.raises(
        ValueError,
        match=r"different sweep or chunking .*chunk_trials auto\); cannot resume .* "
        r"chunk_trials 2$",
    ):
        S.run_sweep(spec, out, resume=True, chunk_trials=2)


def test_summary_intervals_are_student_t_and_wilson(spec, tmp_path):
    import math

    import numpy as np
    from scipy import stats

    summary = S.run_sweep(spec, tmp_path / "o")
    df = S.read_results(tmp_path / "o").to_pandas()
    z = stats.norm.ppf(0.975)
    for cell, g in df.groupby("cell"):
        row = summary[summary["cell"] == cell].iloc[0]
        sw = g["n_switches"].to_numpy(dtype=float)
        n = sw.size
        half = stats.t.ppf(0.975, n - 1) * sw.std(ddof=1) / math.sqrt(n)
        assert row["switches_ci_low"] == max(0.0, sw.mean() - half) and row["switches_ci_high"] == sw.mean() + half
        pc = float(np.mean(sw >= 10))
        centre = (pc + z * z / (2 * n)) / (1 + z * z / n)
        w = z * math.sqrt(pc * (1 - pc) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        assert row["p_chattering_ci_low"] == max(0.0, centre - w)
        assert row["p_chattering_ci_high"] == min(1.0, centre + w)
    assert S._t_quantiles(0.975, np.array([1, 5, 199])).tolist() == [stats.t.ppf(0.975, d) for d in (1, 5, 199)]


def test_a_sweep_does_not_import_scipy_stats(tmp_path):
    code = (
        "import sys\nfrom dqhybrid.montecarlo import sweep as S\n"
        f"spec = S.parse_sweep({SWEEP!r}, 't.toml')\nS.run_sweep(spec, {str(tmp_path / 'o')!r})\n"
        "print('scipy.stats' in sys.modules)"
    )
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "False"
