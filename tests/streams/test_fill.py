"""The compiled fill of counter-stream normals (dqhybrid.streams.fill) against the numpy stream."""

import numpy as np
import pytest

from dqhybrid.streams import counter as C
from dqhybrid.streams import fill_counter


@pytest.mark.parametrize("lanes, n0, count", [(128, 0, 512), (7, 33, 100), (3, 1, 1), (128, 5, 2001)])
def test_fill_gives_the_counter_stream(lanes, n0, count):
    keys = C.trial_keys(9, np.arange(lanes) + 100)
    k0, k1 = np.ascontiguousarray(keys[:, 0]), np.ascontiguousarray(keys[:, 1])
    z = np.full((count + 2, lanes), -7.0)
    b = fill_counter(k0, k1, n0, count, z)
    assert b == n0 & 1  # normal n lands in row n - n0 + b
    ref = C.standard_normals(k0[None, :], k1[None, :], np.arange(n0, n0 + count, dtype=np.uint64)[:, None])
    got = z[b : b + count]
    # equal but for one ulp of exp/log in the rare rejection branches (numpy's and libm's)
    np.testing.assert_allclose(got, ref, rtol=4e-16, atol=0)
    assert np.mean(got == ref) > 0.99
