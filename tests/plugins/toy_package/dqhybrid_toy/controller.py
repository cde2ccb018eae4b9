"""A controller: a latch on the sign of eta with its own band, ``w = -gain h [mu, eta mu']``."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dqhybrid.control import CONTROLLERS, Controller
from dqhybrid.params import param


# the per-element kernels of the compiled backend (dqhybrid's kernel ABI, compiled with numba.njit)
def latch_init(t, y, r, prm, m):
    m[0] = 1.0 if y[0] >= 0.0 else -1.0


def latch_update(t, y, m, r, prm, m_next):
    m_next[0] = -m[0] if m[0] * y[0] < -prm[1] else m[0]


def latch_output(t, y, m, r, prm, u):
    a = -prm[0] * m[0]
    b = -prm[0] * y[0]
    for i in range(3):
        u[i] = a * y[1 + i]
        u[3 + i] = b * y[5 + i]


@CONTROLLERS.register
@dataclass(frozen=True)
class ToyLatch(Controller):
    """A toy hysteresis law: the sign of eta, latched until it is wrong by more than the band."""

    gain: float = param(gt=0, unit="1/s", noun="a gain", doc="the law's gain")
    band: float = param(0.2, gt=0, lt=1, doc="hysteresis band")

    kind: ClassVar[str] = "toy_latch"
    kernels: ClassVar[dict] = {"init": latch_init, "update": latch_update, "output": latch_output}

    def initial_memory(self, t, y, ref=None):
        return np.where(np.asarray(y)[..., :1] >= 0.0, 1.0, -1.0)

    def update(self, t, y, m, ref=None):
        m = np.asarray(m, dtype=np.float64)
        return np.where(m * np.asarray(y)[..., :1] < -self.band, -m, m)

    def output(self, t, y, m, ref=None):
        y = np.asarray(y, dtype=np.float64)
        a = -self.gain * np.asarray(m)[..., 0]
        b = -self.gain * y[..., 0]
        return np.concatenate([a[..., None] * y[..., 1:4], b[..., None] * y[..., 5:8]], axis=-1)
