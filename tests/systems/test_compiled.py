"""The compiled loops of dqhybrid.systems.compiled: the packed state's layout, and the cache tags of every entry point.

The loops' results are tested against the numpy path through
:func:`dqhybrid.montecarlo.run_batch` (tests/montecarlo/).
"""

import types
from pathlib import Path

import numba
import numpy as np
import pytest

import dqhybrid
from dqhybrid import jit
from dqhybrid.robots import serial
from dqhybrid.streams import fill
from dqhybrid.systems.compiled import LANES, common, fast, generic

SRC = Path(dqhybrid.__file__).resolve().parent


@pytest.mark.parametrize("nl,zrows", [(128, 514), (7, 33), (300, 10)])
def test_block_buffers_layout(nl, zrows):
    # performance-only layout (no 4K aliasing between the hot loops' loads and stores): check it
    k0, k1, z, S = fast.block_buffers(nl, zrows)
    assert k0.dtype == k1.dtype == np.uint64 and z.dtype == S.dtype == np.float64
    assert k0.shape == k1.shape == (nl,) and z.shape == (zrows, nl) and S.shape == (fast.N_FIELDS * LANES,)
    assert all(a.flags.c_contiguous for a in (k0, k1, z, S))
    addr = {n: a.ctypes.data for n, a in dict(k0=k0, k1=k1, z=z, S=S).items()}
    assert addr["z"] % 64 == 0  # on a cache line
    for n in ("k0", "k1", "S"):  # half a 1 KiB row from z, mod 1 KiB
        assert (addr[n] - addr["z"]) % 1024 == 512
    spans = sorted((addr[n], addr[n] + a.nbytes) for n, a in dict(k0=k0, k1=k1, z=z, S=S).items())
    assert all(e <= s for (_, e), (s, _) in zip(spans, spans[1:]))  # disjoint
    z[:] = 1.0
    assert np.all(S == 0.0) and np.all(k0 == 0) and np.all(k1 == 0)


def test_packed_state_fields_tile_the_state():
    offsets = {name: value for name, value in vars(fast).items() if name.startswith("F_")}
    assert sorted(offsets.values()) == list(range(fast.N_FIELDS))  # one field each, no gap, no overlap
    assert [offsets[f"F_X{c}"] for c in range(8)] == list(range(offsets["F_X0"], offsets["F_X0"] + 8))
    assert all(type(v) is int for v in offsets.values())  # frozen by numba as compile-time constants


# --- the cache tags ---------------------------------------------------------------


def _targets(obj, names):
    """Python functions whose code compiling ``obj`` compiles (``names``: attribute names the caller uses)."""
    if isinstance(obj, numba.core.dispatcher.Dispatcher):
        return [obj.py_func]
    if isinstance(obj, types.FunctionType):
        return [obj]
    if isinstance(obj, numba.core.extending._Intrinsic):
        return [obj._defn]
    if isinstance(obj, types.ModuleType):  # mod.attr: the attributes the code names
        return [
            t
            for n in names
            if hasattr(obj, n) and not isinstance(getattr(obj, n), types.ModuleType)
            for t in _targets(getattr(obj, n), ())
        ]
    return []


def _files_reached(fn):
    """Every dqhybrid source file defining code that compiling ``fn`` compiles (globals followed transitively)."""
    todo = [(fn.__code__, fn.__globals__)]
    seen, files = set(), set()
    while todo:
        code, g = todo.pop()
        if code in seen:
            continue
        seen.add(code)
        path = Path(code.co_filename).resolve()
        if SRC in path.parents:
            files.add(path)
        todo.extend((c, g) for c in code.co_consts if isinstance(c, types.CodeType))
        for name in code.co_names:
            for target in _targets(g.get(name), code.co_names):
                todo.append((target.__code__, target.__globals__))
    return files


def _path(source):
    return Path(source.__file__ if isinstance(source, types.ModuleType) else source).resolve()


ENTRIES = [
    (common, "final_bad"),
    (common, "finish"),
    (generic, "generic_entry"),
    (generic, "finish_entry"),
    (fast, "fast_short_entry"),
    (fast, "fast_long_entry"),
    (fill, "fill_counter"),
    (serial, "_chain_serial"),
    (serial, "_fkm_serial"),
    (serial, "_fkm_parallel"),
    (serial, "_fkm_jac_serial"),
    (serial, "_fkm_jac_parallel"),
]


@pytest.mark.parametrize("module, name", ENTRIES, ids=[f"{m.__name__.rpartition('.')[2]}.{n}" for m, n in ENTRIES])
def test_cache_tag_covers_every_file_the_entry_point_compiles(module, name):
    entry = getattr(module, name)
    assert isinstance(entry._cache, numba.core.caching.FunctionCache)  # cached on disk
    assert module._TAG == jit.source_tag(*module._SOURCES)
    assert entry.py_func.__qualname__.endswith("_" + module._TAG)  # the tag is in the cache name
    tagged = {_path(s) for s in module._SOURCES} | {_path(jit)}
    reached = _files_reached(entry.py_func)
    assert _path(module) in reached
    missing = sorted(str(p.relative_to(SRC)) for p in reached - tagged)
    assert not missing, f"{module.__name__}.{name} compiles code of {missing}, which its cache tag does not hash"


def test_the_reach_of_an_entry_point_is_followed():
    # the checker itself: the fast loop reaches the laws (through the compiled JF) and the scalar numpy,
    # the generic loop the convergence test (its kernels are called through pointers, tagged apart)
    reached = _files_reached(fast.fast_short_entry.py_func)
    for f in ("algebra/_kernels.py", "control/_laws.py", "systems/compiled/common.py", "jit.py"):
        assert SRC / f in reached, f
    reached = _files_reached(generic.generic_entry.py_func)
    for f in ("algebra/_kernels.py", "systems/compiled/common.py", "systems/compiled/generic.py"):
        assert SRC / f in reached, f
    assert SRC / "streams/counter.py" in _files_reached(fill.fill_counter.py_func)


def _shipped_kernels():
    from dqhybrid.control import CONTROLLERS, MEASUREMENTS
    from dqhybrid.systems import PLANTS, REFERENCES

    out = []
    for component, registry in (
        ("controller", CONTROLLERS),
        ("measurement", MEASUREMENTS),
        ("plant", PLANTS),
        ("reference", REFERENCES),
    ):
        for name, cls in registry.items():
            for role, fn in (getattr(cls, "kernels", None) or {}).items():
                out.append((component, name, role, fn))
    return out


@pytest.mark.parametrize(
    "component, name, role, fn", _shipped_kernels(), ids=[f"{c}.{n}.{r}" for c, n, r, _ in _shipped_kernels()]
)
def test_every_shipped_kernel_is_cached_under_the_tag_of_the_files_it_compiles(component, name, role, fn):
    compiled = generic.compile_kernel(fn, component, role)
    assert isinstance(compiled._cache, numba.core.caching.FunctionCache)
    assert jit.is_kernel_module(fn.__module__)  # registered by its module itself: no list anywhere
    sources = jit.kernel_sources(fn)
    assert compiled.py_func.__qualname__ == f"{fn.__name__}_{jit.source_tag(*sources)}"
    tagged = {p.resolve() for p in sources} | {_path(jit)}
    missing = sorted(str(p.relative_to(SRC)) for p in _files_reached(compiled.py_func) - tagged)
    assert not missing, f"the {component} kernel {name}.{role} compiles code of {missing}, outside its tag"
    assert len(compiled.signatures) == 1  # one explicit signature: what the generic loop's pointers take


@pytest.mark.parametrize("key", [(True, True, True, False), (False, False, False, True)], ids=["all", "none-fused"])
def test_cache_tag_covers_every_file_the_dynamics_loop_compiles(key):
    from dqhybrid.systems.compiled import fast_dynamics as fd

    tagged = {_path(s) for s in fd._SOURCES} | {_path(jit)}
    for entry in fd.entry(*key):
        assert isinstance(entry._cache, numba.core.caching.FunctionCache)
        assert entry.py_func.__qualname__.endswith("_" + fd._TAG)
        reached = _files_reached(entry.py_func)
        assert _path(fd) in reached and SRC / "systems/_dynamics.py" in reached
        missing = sorted(str(p.relative_to(SRC)) for p in reached - tagged)
        assert not missing, f"fast_dynamics entry {key} compiles code of {missing}, which its cache tag does not hash"
