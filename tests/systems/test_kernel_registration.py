"""A kernel module anywhere: a user's file that registers itself compiles as the shipped kernels do.

The module is written to ``tmp_path`` and imported by path (not on ``sys.path``, not in the package).
It calls ``dqhybrid.kernels.kernel_module(__name__)``; its measurement kernel calls the toolkit's
``dqmul`` (by name and through the module), ``np.cos``/``np.where`` (scalar in a kernel) and a
helper of its own named like a shipped algebra function. It runs in ``simulate(..., backend="compiled")``
and equals the numpy path; its disk cache is named after every source it compiles in.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import textwrap

import numpy as np
import pytest

from dqhybrid import jit, kernels
from dqhybrid.control import HybridHysteresis
from dqhybrid.systems import RigidBodyKinematics, ScrewMotion, simulate
from dqhybrid.testing import random_unit_dual_quaternions

SOURCE = textwrap.dedent(
    '''
    """A user's measurement model: the pose error seen through a fixed rotation about z, plus noise on eta."""

    from dataclasses import dataclass
    from typing import ClassVar

    import numpy as np

    from dqhybrid import algebra
    from dqhybrid import kernels as dk
    from dqhybrid.control import MeasurementModel
    from dqhybrid.kernels import dqmul, kernel_module
    from dqhybrid.params import param

    kernel_module(__name__)

    SCALE = 0.5


    def sinc_and_c2(angle):  # the name of a shipped algebra function: this module's own wins here
        return np.cos(SCALE * angle), np.sin(SCALE * angle)


    def rotated_measure(t, e, z, s, prm, dt, y):
        c, q = sinc_and_c2(prm[0])
        p = dqmul(c, 0.0, 0.0, q, 0.0, 0.0, 0.0, 0.0, e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7])
        p = dk.dqmul(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for i in range(8):
            y[i] = p[i]
        y[0] = np.where(prm[1] > 0.0, p[0] + prm[1] * z[0], p[0])


    @dataclass(frozen=True)
    class Rotated(MeasurementModel):
        """The error seen through a rotation of ``angle`` about z, and Gaussian noise on eta."""

        angle: float = param(doc="the rotation angle", unit="rad")
        std: float = param(0.0, ge=0, doc="noise standard deviation on eta")

        kind: ClassVar[str] = "user_rotated"
        n_normals: ClassVar[int] = 1
        kernels: ClassVar[dict] = {"measure": rotated_measure}

        def measure(self, t, x, z=None, state=None, dt=None):
            half = SCALE * self.angle
            rot = np.array([np.cos(half), 0.0, 0.0, np.sin(half), 0.0, 0.0, 0.0, 0.0])
            y = algebra.mul(rot, np.asarray(x, dtype=np.float64)[..., :8])
            y[..., 0] = y[..., 0] + self.std * np.asarray(z)[..., 0]
            return y, state
    '''
)


def _import(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def user_module(tmp_path):
    name = "user_rotated_sensor"
    path = tmp_path / f"{name}.py"
    path.write_text(SOURCE, encoding="utf-8")
    mod = _import(path, name)
    yield mod
    del sys.modules[name]


def test_a_registered_kernel_in_a_users_file_runs_compiled_as_numpy(user_module):
    assert kernels.is_kernel_module(user_module.__name__)
    x0 = random_unit_dual_quaternions(np.random.default_rng(3), (6,))
    ref = ScrewMotion(twist=(0.0, 0.0, 0.4, 0.1, 0.0, 0.0))
    runs = [
        simulate(
            RigidBodyKinematics(),
            HybridHysteresis(1.0, 1.0, 0.3),
            x0,
            1.0,
            period=0.01,
            measurement=user_module.Rotated(angle=0.3, std=0.05),
            reference=ref,
            seed=11,
            backend=backend,
        )
        for backend in ("numpy", "compiled")
    ]
    a, b = runs
    assert (a.backend, b.backend) == ("numpy", "compiled")
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.memory, a.memory)
    # the rotation really acted (the measurement is not the error)
    assert np.max(np.abs(a.y[:, :, :8] - a.error[:-1, :, :8])) > 0.1


def test_it_calls_the_compiled_algebra_and_is_cached_under_its_sources(user_module, tmp_path):
    fn = user_module.rotated_measure
    k = kernels.compile_kernel(fn, "measurement", "measure")
    assert k is kernels.compile_kernel(fn, "measurement", "measure")  # memoised
    assert k.targetoptions["nogil"] and k.targetoptions["error_model"] == "numpy"
    # its globals: the module's own, with the toolkit's functions compiled and np the scalar stand-in
    g = k.py_func.__globals__
    assert g["dqmul"] is jit.kernel_function(kernels.dqmul)
    assert g["sinc_and_c2"] is jit.kernel_function(fn.__globals__["sinc_and_c2"])
    assert g["np"].cos is math.cos and g["np"].exp is np.exp  # scalar where numpy would allocate, else numpy
    sources = [p.name for p in jit.kernel_sources(fn)]
    assert sources[0] == "user_rotated_sensor.py" and {"_kernels.py", "kernels.py"} <= set(sources)
    tag = jit.source_tag(*jit.kernel_sources(fn))
    assert k.py_func.__qualname__ == f"rotated_measure_{tag}"
    cached = sorted(p.name for p in (tmp_path / "__pycache__").glob("*.nbi"))
    line = fn.__code__.co_firstlineno
    assert cached == [
        f"user_rotated_sensor.rotated_measure_{tag}-{line}.py{sys.version_info[0]}{sys.version_info[1]}.nbi"
    ]
    e, z, y = np.eye(8)[0], np.zeros(1), np.empty(8)
    k(0.0, e, z, np.zeros(0), np.array([np.pi, 0.0]), 0.01, y)
    np.testing.assert_allclose(y, [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], atol=1e-15)  # a half turn about z


def test_an_edit_of_any_source_compiled_in_changes_the_cache_name(user_module, tmp_path):
    fn = user_module.rotated_measure
    before = jit.source_tag(*jit.kernel_sources(fn))
    path = tmp_path / "user_rotated_sensor.py"
    path.write_text(SOURCE.replace("SCALE = 0.5", "SCALE = 0.25"), encoding="utf-8")
    assert jit.source_tag(*jit.kernel_sources(fn)) != before
    path.write_text(SOURCE, encoding="utf-8")
    assert jit.source_tag(*jit.kernel_sources(fn)) == before


def test_an_unregistered_kernel_is_compiled_plainly_and_a_bad_one_is_named(tmp_path):
    def plain(e, m, prm):
        return 1.0 - e[0]

    k = kernels.compile_kernel(plain, "controller", "lyapunov")
    assert k(np.full(8, 0.25), np.zeros(1), np.zeros(0)) == 0.75
    assert not kernels.is_kernel_module(__name__)

    def broken(e, m, prm):
        return undefined_helper(e)  # noqa: F821 - the point: a name numba cannot type

    with pytest.raises(
        TypeError, match=r"the controller kernel 'lyapunov' \(.*broken'\) does not compile.*kernel_module"
    ):
        kernels.compile_kernel(broken, "controller", "lyapunov")
    with pytest.raises(
        ValueError, match=r"Expected a role of the controller \['init', 'update', 'output', 'lyapunov'\], got 'step'"
    ):
        kernels.compile_kernel(plain, "controller", "step")
    with pytest.raises(ValueError, match=r"Expected a component of the kernel ABI .*got 'sensor'"):
        kernels.compile_kernel(plain, "sensor", "measure")


def test_registration_refuses_what_is_not_an_imported_module():
    with pytest.raises(ValueError, match="Expected the name of an imported module .* got 'no_such_module_here'"):
        kernels.kernel_module("no_such_module_here")
    with pytest.raises(TypeError, match="Expected a module name .* got module"):
        kernels.kernel_module(sys)
    with pytest.raises(ValueError, match="Expected a function of a registered kernel module, got 'test_registration"):
        jit.kernel_function(test_registration_refuses_what_is_not_an_imported_module)


def test_every_shipped_kernel_module_is_registered_and_no_list_is_kept():
    import dqhybrid.systems  # noqa: F401 - imports every shipped component
    from dqhybrid.systems.compiled import generic

    assert not hasattr(generic, "SCALAR_KERNEL_MODULES")
    shipped = {
        "dqhybrid.algebra._kernels",
        "dqhybrid.control._laws",
        "dqhybrid.control._measure",
        "dqhybrid.control._wrench",
        "dqhybrid.systems._dynamics",
        "dqhybrid.systems._kernels",
        "dqhybrid.systems._references",
        "dqhybrid.kernels",
    }
    assert shipped <= set(kernels.kernel_modules())
