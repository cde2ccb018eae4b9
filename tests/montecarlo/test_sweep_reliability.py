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

SRC = str(Path(S.__file__).resolve().parents[2])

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
    return subprocess.run([sys.executable, "-m", "dqhybrid", "sweep", *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=timeout, cwd=cwd)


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
    ([('"noise.std" = [0.0, 0.3]', '"noise.std" = [0.0, 0.3]\nperiod = [0.02, 1e-300]')], "grid.period = 1e-300",
     "1e+09", "MAX_STEPS_PER_TRIAL"),
    ([("trials = 6", "trials = 1000000000"), ("horizon = 0.4", "horizon = 1000.0")], "trials = 1000000000", "1e+13",
     "MAX_TRAJ_STEPS"),
    ([("trials = 6", "trials = 300000"), ("chunk_trials = 4", "chunk_trials = 1")], "chunk_trials = 1", "1e+06",
     "MAX_CHUNKS"),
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
    text = SWEEP.replace('"noise.std" = [0.0, 0.3]', '"noise.std" = [' + ", ".join(["0.1"] * 2000) + "]\n"
                         '"controller.k1" = [' + ", ".join(["1.0"] * 1000) + "]")
    with pytest.raises(S.SweepError, match=r"grid = .*4e\+06 cells, more than the limit of 1e\+06 \(MAX_CHUNKS"):
        S.parse_sweep(text, source="big.toml")


def test_the_limits_themselves_are_allowed():
    # exactly MAX_STEPS_PER_TRIAL samples in the one cell: accepted (the limits are inclusive)
    text = SWEEP.replace("period = 0.02", "period = 1.0").replace("horizon = 0.4", "horizon = 1e9")
    spec = S.parse_sweep(text[:text.index("[grid]")], source="edge.toml")
    assert S._steps(spec.base["period"], spec.base["horizon"]) == S.MAX_STEPS_PER_TRIAL


def test_chunk_plan_checks_the_count_before_building_the_list():
    text = SWEEP.replace("trials = 6", "trials = 1000000000").replace("horizon = 0.4", "horizon = 0.02")
    text = text[:text.index("[grid]")].replace("chunk_trials = 4", "chunk_trials = 100000000")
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
