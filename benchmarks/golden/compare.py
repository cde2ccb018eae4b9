"""Compare a ``dqhybrid reproduce`` results folder with a golden copy, number for number.

The golden copies were written before the "one closed loop" redesign
(``full/``: ``dqhybrid reproduce``; ``quick/``: ``dqhybrid reproduce --quick``)
on the machine named in ``machine.json``. Every numeric leaf of ``report.json``
and ``experiments/*.json`` must be identical (``==``, NaN equal to NaN), and so
must every boolean; run times (``elapsed_s``, ``timing``) are skipped, and so are
the entries of experiments the golden copy does not have (those added since, e.g.
the dynamic level beyond the paper: they have no golden numbers). Text
that differs is listed separately: a changed wording is not a changed result,
but it is shown so that a reviewer sees it.

Usage::

    python benchmarks/golden/compare.py RESULTS_DIR [GOLDEN_DIR]
    python benchmarks/golden/compare.py --machine    # exit 0 where this machine is the golden one's

Round-off differs between processors and library versions (and a chaotic run, such as the
aliased pseudoinverse run of experiment 5, turns it into visible differences), so the golden
copies are exact only where :func:`machine_differences` is empty; elsewhere ``.ci/check-wheel``
compares the wheel's results with the checkout's own, on the same machine.

``GOLDEN_DIR`` defaults to ``full/`` or ``quick/`` by the results' own
``settings.paper.quick``. Exit status 1 if any number or boolean differs.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: Keys whose values are run times, skipped at any depth.
VOLATILE = {"elapsed_s", "timing"}


def _walk(a, b, path, numbers, texts):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if k in VOLATILE:
                continue
            if k not in a or k not in b:
                (numbers if _has_numbers(a.get(k, b.get(k))) else texts).append(
                    f"{path}/{k}: only in {'golden' if k in a else 'result'}")
                continue
            _walk(a[k], b[k], f"{path}/{k}", numbers, texts)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            numbers.append(f"{path}: length {len(a)} (golden) vs {len(b)} (result)")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            _walk(x, y, f"{path}[{i}]", numbers, texts)
    elif isinstance(a, str) and isinstance(b, str):
        if a != b:
            texts.append(f"{path}: {a!r} (golden) vs {b!r} (result)")
    elif isinstance(a, (bool, int, float, type(None))) and isinstance(b, (bool, int, float, type(None))):
        same = (a == b and type(a) is type(b) or (isinstance(a, (int, float)) and isinstance(b, (int, float))
                and not isinstance(a, bool) and not isinstance(b, bool) and a == b))
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
            same = True
        if not same:
            numbers.append(f"{path}: {a!r} (golden) vs {b!r} (result)")
    else:
        numbers.append(f"{path}: {type(a).__name__} (golden) vs {type(b).__name__} (result)")


def _has_numbers(v):
    if isinstance(v, dict):
        return any(_has_numbers(x) for x in v.values())
    if isinstance(v, list):
        return any(_has_numbers(x) for x in v)
    return isinstance(v, (bool, int, float))


def _only_golden_experiments(report, golden_report):
    """``report`` without the claims, verdicts and settings of experiments the golden report lacks."""
    known = set(golden_report["settings"].get("status", {}))
    out = dict(report)
    for key in ("claims", "verdicts"):
        out[key] = [c for c in report.get(key, []) if c.get("experiment") in known]
    settings = dict(report["settings"])
    for key in ("experiments", "status", "elapsed_s"):
        if isinstance(settings.get(key), dict):
            settings[key] = {k: v for k, v in settings[key].items() if k in known}
    out["settings"] = settings
    return out


def machine_differences():
    """``{key: (golden machine's, this machine's)}`` for every fact of ``machine.json`` that differs here."""
    import llvmlite.binding as ll
    import mujoco
    import numba
    import numpy
    import pinocchio

    meta = json.loads((HERE / "machine.json").read_text())
    feats = ll.get_host_cpu_features()
    here = {
        "cpu_name": ll.get_host_cpu_name(),
        "fma": bool(feats.get("fma")),
        "avx512f": bool(feats.get("avx512f")),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "mujoco": mujoco.__version__,  # the torque-level experiments' physics and dynamics
        "pinocchio": pinocchio.__version__,
    }
    return {k: (meta.get(k), v) for k, v in here.items() if meta.get(k) != v}


def compare(results, golden=None):
    """``(number_differences, text_differences)``: lists of one-line descriptions."""
    results = Path(results)
    report = json.loads((results / "report.json").read_text())
    if golden is None:
        golden = HERE / ("quick" if report["settings"]["paper"]["quick"] else "full")
    golden = Path(golden)
    numbers, texts = [], []
    files = ["report.json"] + sorted(f"experiments/{p.name}" for p in (golden / "experiments").glob("*.json"))
    for name in files:
        if not (results / name).is_file():
            numbers.append(f"{name}: missing from the results")
            continue
        gold, res = json.loads((golden / name).read_text()), json.loads((results / name).read_text())
        if name == "report.json":
            res = _only_golden_experiments(res, gold)
        _walk(gold, res, name, numbers, texts)
    return numbers, texts


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv == ["--machine"]:
        differ = machine_differences()
        for key, (gold, here) in differ.items():
            print(f"machine {key}: {gold!r} (golden) vs {here!r} (here)")
        return 1 if differ else 0
    if not 1 <= len(argv) <= 2:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        print("usage: python benchmarks/golden/compare.py RESULTS_DIR [GOLDEN_DIR]", file=sys.stderr)
        return 2
    numbers, texts = compare(*argv)
    for line in texts:
        print(f"text   {line}")
    for line in numbers:
        print(f"NUMBER {line}")
    print(f"{len(numbers)} numbers or booleans differ, {len(texts)} texts differ")
    return 1 if numbers else 0


if __name__ == "__main__":
    raise SystemExit(main())
