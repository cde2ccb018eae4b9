"""The type hints ``py.typed`` promises: every public callable is annotated, and mypy uses them.

(a) Every function, method and property reachable from a module's ``__all__``
(and the public methods of the public classes) has annotations on all its
parameters and its return. Numba entry points (dispatchers, intrinsics) are
typed by numba at compile time and are skipped; so are members inherited from
outside the package (``Mapping``, ``Enum``, dataclass-generated ``__init__``).

(b) mypy, run on a few lines of user code, reports an error for a wrong
argument type and none for the correct calls (the whole-package check is the
CI step ``python -m mypy src/dqhybrid``).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import dqhybrid

SRC = Path(dqhybrid.__file__).resolve().parent.parent


def _modules():
    names = ["dqhybrid"]
    for info in pkgutil.walk_packages(dqhybrid.__path__, "dqhybrid."):
        if not info.name.endswith("__main__"):
            names.append(info.name)
    return sorted(names)


def _ours(fn) -> bool:
    return (getattr(fn, "__module__", "") or "").startswith("dqhybrid")


def _missing(fn, skip_first: bool) -> list[str]:
    """Names of the unannotated parameters of ``fn`` (and ``"return"``)."""
    sig = inspect.signature(fn)
    params = list(sig.parameters.values())
    if skip_first and params:
        params = params[1:]
    out = [p.name for p in params if p.annotation is inspect.Parameter.empty]
    if sig.return_annotation is inspect.Signature.empty:
        out.append("return")
    return out


def _generated(fn) -> bool:
    """A dataclass's generated ``__init__``/``__repr__``/... (compiled from a string)."""
    code = getattr(fn, "__code__", None)
    return code is not None and code.co_filename.startswith("<")


def _class_members(cls):
    """``(qualified name, function, skip_first)`` of the methods and properties ``cls`` defines itself."""
    for name, member in vars(cls).items():
        if name.startswith("_") and name != "__init__":
            continue
        if isinstance(member, property):
            if member.fget is not None and _ours(member.fget):
                yield f"{cls.__qualname__}.{name}", member.fget, True
        elif isinstance(member, staticmethod):
            if _ours(member.__func__):
                yield f"{cls.__qualname__}.{name}", member.__func__, False
        elif isinstance(member, classmethod):
            if _ours(member.__func__):
                yield f"{cls.__qualname__}.{name}", member.__func__, True
        elif inspect.isfunction(member) and _ours(member) and not _generated(member):
            yield f"{cls.__qualname__}.{name}", member, True


def _public_callables():
    seen = set()
    for modname in _modules():
        module = importlib.import_module(modname)
        for attr in getattr(module, "__all__", ()):
            obj = getattr(module, attr)
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj) and _ours(obj):
                yield f"{obj.__module__}.{obj.__qualname__}", obj, False
            elif inspect.isclass(obj) and _ours(obj):
                for qualname, fn, skip_first in _class_members(obj):
                    yield f"{obj.__module__}.{qualname}", fn, skip_first


PUBLIC = sorted(_public_callables(), key=lambda item: item[0])


def test_the_walk_finds_the_public_api():
    names = {name for name, _, _ in PUBLIC}
    assert len(PUBLIC) > 300
    for expected in (
        "dqhybrid.algebra.dualquat.mul",
        "dqhybrid.systems.simulate.simulate",
        "dqhybrid.control.controllers.HybridHysteresis.twist",
        "dqhybrid.robots.serial.SerialManipulator.fkm",
        "dqhybrid.hybrid.arc.HybridArc.final_time",
        "dqhybrid.params.Registry.register",
        "dqhybrid.systems.solution.Solution.hybrid_arc",
    ):
        assert expected in names


@pytest.mark.parametrize("name, fn, skip_first", PUBLIC, ids=[name for name, _, _ in PUBLIC])
def test_public_callable_is_annotated(name, fn, skip_first):
    missing = _missing(fn, skip_first)
    assert not missing, f"{name}: no annotation on {', '.join(missing)}"


def test_the_check_sees_a_missing_annotation():
    def f(x, y: int):
        return x

    assert _missing(f, False) == ["x", "return"]


# --- mypy on user code -------------------------------------------------------

GOOD = """\
import numpy as np
import dqhybrid.algebra
from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.systems import RigidBodyKinematics, simulate

x0 = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
law = HybridHysteresis(1.0, 1.0, 0.3)
sol = simulate(RigidBodyKinematics(), law, x0, 10.0, period=0.01, measurement=EtaGaussian(0.1), seed=1)
n: int = sol.x.shape[0]
y = dqhybrid.algebra.mul(1, [0, 1, 0, 0, 0, 0, 0, 0])
z = dqhybrid.algebra.log(dqhybrid.algebra.normalize(y + x0))
"""

#: Lines 7-10 are type errors: a str horizon, a str gain, a str dual quaternion, a plant as the controller.
BAD = """\
import numpy as np
import dqhybrid.algebra
from dqhybrid.control import HybridHysteresis
from dqhybrid.systems import RigidBodyKinematics, simulate

x0 = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), x0, "ten")
HybridHysteresis("fast", 1.0, 0.3)
dqhybrid.algebra.mul(1, "x")
simulate(RigidBodyKinematics(), RigidBodyKinematics(), x0, 10.0)
"""
BAD_LINES = {
    7: ('"simulate"', '"str"', '"float"'),
    8: ('"HybridHysteresis"', '"str"'),
    9: ('"mul"', '"str"'),
    10: ('"simulate"', '"Controller"'),
}


@pytest.fixture(scope="module")
def mypy_report(tmp_path_factory):
    api = pytest.importorskip("mypy.api")
    tmp = tmp_path_factory.mktemp("typing")
    (tmp / "good.py").write_text(GOOD)
    (tmp / "bad.py").write_text(BAD)
    config = tmp / "mypy.ini"
    # mypy_path: the package under test (not whatever copy the environment installed)
    config.write_text(
        f"[mypy]\npython_version = 3.11\nmypy_path = {SRC}\nfollow_imports = silent\n"
        f"ignore_missing_imports = True\ncache_dir = {tmp / 'cache'}\n"
    )
    stdout, stderr, status = api.run(
        ["--config-file", str(config), "--no-error-summary", str(tmp / "good.py"), str(tmp / "bad.py")]
    )
    errors = {}
    for line in stdout.splitlines():
        m = re.match(r"(.*?):(\d+): error: (.*)", line)
        if m:
            errors.setdefault(Path(m.group(1)).name, {}).setdefault(int(m.group(2)), []).append(m.group(3))
    return errors, stdout + stderr


def test_mypy_accepts_the_correct_calls(mypy_report):
    errors, output = mypy_report
    assert "good.py" not in errors, output


def test_mypy_rejects_wrong_argument_types(mypy_report):
    errors, output = mypy_report
    bad = errors.get("bad.py", {})
    assert set(bad) == set(BAD_LINES), output
    for line, words in BAD_LINES.items():
        assert any(all(w in msg for w in words) for msg in bad[line]), output
