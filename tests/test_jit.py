"""The compile helper dqhybrid.jit: compiled per-component kernels, source tags, cached entry points."""

import importlib.util
import math
import sys
import types

import numba
import numpy as np
import pytest

from dqhybrid import jit
from dqhybrid.algebra import _kernels as K
from dqhybrid.control import _laws as L

J = jit.compile_functions(K, L)
JF = jit.compile_functions(K, L, fastmath={"contract"})

rng = np.random.default_rng(7)
X = [tuple(float(v) for v in row) for row in rng.standard_normal((20, 8))]
ANGLES = [0.0, 1e-9, 3e-4, 5e-4, 7e-3, 1e-2, 0.3, 2.0, 9.0]

# (name, arguments) of functions made of arithmetic only: compiled == numpy, bit for bit
EXACT = [
    ("qmul", lambda x: x),
    ("dqmul", lambda x: x + x[::-1]),
    ("dq_renormalize", lambda x: x),
    ("dq_normalize", lambda x: x),
    ("dq_exp_pure_short", lambda x: tuple(1e-2 * v for v in x[:3]) + x[3:6]),
    ("dq_exp_pure_small", lambda x: tuple(3e-2 * v for v in x[:3]) + x[3:6]),
    ("dq_step_along_parts", lambda x: x + (x[1] ** 2 + x[2] ** 2 + x[3] ** 2, -0.01, 0.02, 0.99, -0.33, 0.98)),
    ("hysteresis_update", lambda x: (x[0], 1.0, 0.3)),
    ("hysteresis_update", lambda x: (x[0], -1.0, 0.0)),
    ("hybrid_twist", lambda x: x + (1.0, 0.7, 0.4)),
    ("hybrid_twist_gains", lambda x: (x[0], -1.0, 0.7, 0.4)),
    ("sgn_bar", lambda x: (x[0],)),
    ("branch_update", lambda x: (x[0],)),
]
# functions with sin, cos, atan2 or sqrt: numpy's and libm's may differ in the last bit
CLOSE = [
    ("dq_exp_pure", lambda x: x[:6]),
    ("dq_log_unit", lambda x: tuple(np.asarray(K.dq_normalize(*x)).tolist())),
    ("discontinuous_twist", lambda x: x + (1.0, 0.8)),
    ("attitude_twist", lambda x: x + (-1.0, 1.2)),
]


def _as_tuple(value):
    return tuple(float(v) for v in (value if isinstance(value, tuple) else (value,)))


@pytest.mark.parametrize("name, make", EXACT, ids=[e[0] for e in EXACT])
def test_compiled_equals_the_numpy_function_bit_for_bit(name, make):
    for x in X:
        args = make(x)
        ref = _as_tuple(getattr(K if hasattr(K, name) else L, name)(*args))
        assert _as_tuple(J[name](*args)) == ref


@pytest.mark.parametrize("name, make", CLOSE, ids=[c[0] for c in CLOSE])
def test_compiled_equals_the_numpy_function_to_round_off(name, make):
    for x in X:
        args = make(x)
        ref = _as_tuple(getattr(K if hasattr(K, name) else L, name)(*args))
        np.testing.assert_allclose(_as_tuple(J[name](*args)), ref, rtol=4e-16, atol=1e-15)


@pytest.mark.parametrize("phi_sq", ANGLES)
def test_compiled_angle_functions_take_every_branch(phi_sq):
    for name in ("sinc_c2_cos_tiered", "sinc_c2_cos", "sinc_and_c2"):
        np.testing.assert_allclose(J[name](phi_sq), getattr(K, name)(phi_sq), rtol=4e-16, atol=0)


def test_fastmath_contract_changes_round_off_only():
    for x in X:
        x = J["dq_normalize"](*x)
        args = x + (x[1] ** 2 + x[2] ** 2 + x[3] ** 2, -0.01, 0.02, 0.99, -0.33, 0.98)
        np.testing.assert_allclose(
            JF["dq_step_along_parts"](*args), J["dq_step_along_parts"](*args), rtol=0, atol=1e-15
        )


def test_functions_call_each_other_compiled_and_inline_into_callers():
    Ji = jit.compile_functions(K, inline="always")
    dqmul = Ji["dqmul"]

    @numba.njit
    def square(a0, a1, a2, a3, a4, a5, a6, a7):
        return dqmul(a0, a1, a2, a3, a4, a5, a6, a7, a0, a1, a2, a3, a4, a5, a6, a7)

    x = X[0]
    assert square(*x) == J["dqmul"](*x, *x) == _as_tuple(K.dqmul(*x, *x))


def test_a_function_name_defined_twice_is_refused():
    with pytest.raises(ValueError, match="distinct function names, got 'qmul' in both"):
        jit.compile_functions(K, K)


def test_constants_of_one_name_must_agree():
    a, b = types.ModuleType("a"), types.ModuleType("b")
    a.BOUND, b.BOUND = 1e-2, 5e-4
    with pytest.raises(ValueError, match="constants to agree, got 'BOUND' = 0.01 and, in b, 0.0005"):
        jit.compile_functions(a, b)
    b.BOUND = 1e-2
    assert jit.compile_functions(a, b) == {}


def test_scalar_numpy_stand_in():
    snp = jit.scalar_numpy()
    assert snp.where(True, 1.0, 2.0) == 1.0 and snp.where(False, 1.0, 2.0) == 2.0
    assert snp.sqrt is math.sqrt and snp.arctan2 is math.atan2 and snp.abs is abs
    assert jit.scalar_numpy() is not snp  # one per compile_functions call


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def test_source_tag_follows_every_source(tmp_path):
    a = _write(tmp_path / "a.py", "def f(x):\n    return x + 1.0\n")
    b = _write(tmp_path / "b.py", "def g(x):\n    return 2.0 * x\n")
    tag = jit.source_tag(a, b)
    assert len(tag) == 12 and int(tag, 16) >= 0
    assert jit.source_tag(str(a), b) == tag  # a path or its string
    assert jit.source_tag(K) == jit.source_tag(K.__file__)  # a module is its file
    assert jit.source_tag(b, a) != tag and jit.source_tag(a) != tag  # order and set of files count
    _write(b, "def g(x):\n    return 3.0 * x\n")
    assert jit.source_tag(a, b) != tag  # an edit of any file changes the tag
    _write(b, "def g(x):\n    return 2.0 * x\n")
    assert jit.source_tag(a, b) == tag
    with pytest.raises(TypeError, match="module or a path"):
        jit.source_tag(3)


def _import(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_cached_entry_is_cached_under_its_tag(tmp_path):
    src = _write(tmp_path / "entry_mod.py", "SCALE = 3.0\n\ndef twice(x):\n    return SCALE * x + 1.0\n")
    mod = _import(src, "entry_mod")
    try:
        tag = jit.source_tag(src)
        entry = jit.cached_entry(mod.twice, tag)
        other = jit.cached_entry(mod.twice, tag, dict(mod.__dict__, SCALE=5.0), name="five")
        assert entry(2.0) == 7.0 and other(2.0) == 11.0
        assert entry.py_func.__qualname__ == f"twice_{tag}" and other.py_func.__qualname__ == f"five_{tag}"
        assert entry.targetoptions["nogil"] and entry.targetoptions["error_model"] == "numpy"
        assert mod.twice(2.0) == 7.0  # fn itself stays a Python function
        names = sorted(p.name for p in (tmp_path / "__pycache__").glob("*.nbi"))
        assert names == sorted(
            [
                f"entry_mod.five_{tag}-3.py311.nbi".replace("py311", _pytag()),
                f"entry_mod.twice_{tag}-3.py311.nbi".replace("py311", _pytag()),
            ]
        )
    finally:
        del sys.modules["entry_mod"]


def _pytag():
    return f"py{sys.version_info[0]}{sys.version_info[1]}"


def test_prefer_wide_vectors_sets_the_llvm_attribute():
    @numba.njit
    def add(a, b, out):
        jit.prefer_wide_vectors()
        for i in range(out.size):
            out[i] = a[i] + b[i]

    a = np.arange(64.0)
    out = np.empty(64)
    add(a, a, out)
    np.testing.assert_array_equal(out, 2 * a)
    assert '"prefer-vector-width"="512"' in add.inspect_llvm(add.signatures[0])


def test_borrowed_arrays_are_views_without_reference_counts():
    import numba
    import numpy as np

    from dqhybrid.jit import borrowed, borrowed_row

    @numba.njit
    def fill(a, v):
        for i in range(a.shape[0]):
            a[i] = v

    @numba.njit
    def use(x, r):
        rb = borrowed(r)
        for i in range(x.shape[0]):
            fill(borrowed_row(x, i), rb[0] + i)  # writes through the view
        return borrowed_row(x, 2)[1]

    x, r = np.zeros((4, 3)), np.array([10.0])
    assert use(x, r) == 12.0
    np.testing.assert_array_equal(x, [[10.0] * 3, [11.0] * 3, [12.0] * 3, [13.0] * 3])


# --- kernel modules: registration, their namespaces, their sources ---------------


def test_scalar_numpy_keeps_numpys_other_names():
    snp = jit.scalar_numpy()
    assert snp.exp is np.exp and snp.pi == np.pi and snp.where is not np.where


def test_a_registered_function_is_compiled_with_the_compiled_algebra():
    kf = jit.kernel_function(L.hybrid_twist)
    assert kf is jit.kernel_function(L.hybrid_twist)  # memoised
    assert kf.py_func.__globals__["dqmul"] is jit.kernel_function(K.dqmul)
    assert jit.kernel_function(L.hybrid_twist, fastmath={"contract"}) is not kf  # per flags
    for x in X:
        args = x + (1.0, 0.7, 0.4)
        assert _as_tuple(kf(*args)) == _as_tuple(J["hybrid_twist"](*args)) == _as_tuple(L.hybrid_twist(*args))
    with pytest.raises(ValueError, match="Expected inline 'never' or 'always', got 'sometimes'"):
        jit.kernel_function(K.qmul, inline="sometimes")


def test_registered_modules_keep_their_own_names(tmp_path):
    head = "from dqhybrid.jit import kernel_module\nkernel_module(__name__)\n\n"
    a = _import(
        _write(tmp_path / "kma.py", head + "def h(x):\n    return x + 1.0\n\ndef f(x):\n    return h(x)\n"), "kma"
    )
    b = _import(_write(tmp_path / "kmb.py", head + "from kma import f\n\ndef h(x):\n    return 10.0 * x\n\ndef g(x):\n    return f(x) + h(x)\n"), "kmb")  # fmt: skip
    try:
        assert jit.kernel_modules()[-2:] == ("kma", "kmb") and jit.is_kernel_module("kmb")
        assert jit.kernel_function(b.g)(2.0) == 3.0 + 20.0  # a's h in f, b's own h in g: one name, two functions
        assert [p.name for p in jit.kernel_sources(b.g)] == ["kmb.py", "kma.py"]
        # a reload is seen: what compiles next uses the module's names as they are now
        _write(tmp_path / "kma.py", head + "def h(x):\n    return x + 20.0\n\ndef f(x):\n    return h(x)\n")
        a.__spec__.loader.exec_module(a)  # a reload (another length: the bytecode cache checks size and mtime)
        assert jit.kernel_function(a.f)(2.0) == 22.0
    finally:
        del sys.modules["kma"], sys.modules["kmb"]
