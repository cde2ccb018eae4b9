"""A measurement model: a constant bias plus Gaussian noise on eta."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dqhybrid.control import MEASUREMENTS, MeasurementModel
from dqhybrid.params import param


def bias_measure(t, e, z, s, prm, dt, y):  # the compiled backend's kernel
    for c in range(y.shape[0]):
        y[c] = e[c]
    y[0] = e[0] + prm[0] + prm[1] * z[0]


@MEASUREMENTS.register
@dataclass(frozen=True)
class ToyBias(MeasurementModel):
    """A bias plus Gaussian noise on eta."""

    bias: float = param(doc="constant bias on eta")
    std: float = param(0.0, ge=0, doc="noise standard deviation")

    kind: ClassVar[str] = "toy_bias"
    n_normals: ClassVar[int] = 1
    kernels: ClassVar[dict] = {"measure": bias_measure}

    def measure(self, t, x, z=None, state=None, dt=None):
        y = np.array(np.broadcast_to(x, np.broadcast_shapes(np.shape(x), np.shape(z)[:-1] + (8,))))
        y[..., 0] = y[..., 0] + self.bias + self.std * np.asarray(z)[..., 0]
        return y, state
