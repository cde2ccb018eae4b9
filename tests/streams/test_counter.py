"""Counter-based normals (dqhybrid.streams.counter) and the noise sources (dqhybrid.streams)."""

import numba
import numpy as np
import pytest
from scipy import stats

from dqhybrid.streams import counter as C

u = np.uint64

# Random123's published known-answer vectors of Philox4x32-10.
KAT = [
    ((0, 0, 0, 0), (0, 0), (0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8)),
    ((0xFFFFFFFF,) * 4, (0xFFFFFFFF,) * 2, (0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD)),
    (
        (0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344),
        (0xA4093822, 0x299F31D0),
        (0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1),
    ),
]


@pytest.mark.parametrize("ctr,key,expected", KAT)
def test_philox_known_answers(ctr, key, expected):
    got = C.philox4x32_10(*(u(v) for v in ctr), *(u(v) for v in key))
    assert tuple(int(v) for v in got) == expected
    arr = C.philox4x32_10(*(np.array([v], dtype=np.uint64) for v in ctr + key))
    assert tuple(int(v[0]) for v in arr) == expected


def test_ziggurat_tables_close():
    assert abs(C._ZCLOSURE) < 1e-14  # equal-area closure of the top layer
    assert C._ZX[1] == C.ZIGGURAT_R and C._ZX[C.ZIGGURAT_LAYERS] == 0.0


def test_first_try_acceptance_rate():
    # P(accept at once) = mean over layers of x_{i+1}/x_i (k_i / 2^52); 1e6 draws, 5 sigma
    p = C._ZK.mean() * 2.0**-52
    assert 0.995 < p < 0.998  # 1024 layers: ~0.4 % rejected first tries
    n = np.arange(1_000_000, dtype=np.uint64)
    ok = C.ziggurat_first(C.random_bits(u(3), u(4), n, u(0)))[2]
    assert abs(ok.mean() - p) < 5 * np.sqrt(p * (1 - p) / n.size)


def test_normals_distribution():
    z = C.trial_normals(5, np.arange(100), 0, 10_000, 1).ravel()  # 1e6 draws
    se = 1.0 / np.sqrt(z.size)
    assert abs(z.mean()) < 5 * se
    assert abs(z.var() - 1.0) < 5 * np.sqrt(2) * se
    assert abs(stats.kurtosis(z)) < 5 * np.sqrt(24) * se
    assert stats.kstest(z, "norm").pvalue > 1e-4
    assert np.abs(z).max() > 4.0  # the tail method is exercised


def test_independence_across_trials_and_counters():
    z = C.trial_normals(1, np.arange(400), 0, 500, 2)
    a, b = z[:, :, 0].ravel(), z[:, :, 1].ravel()
    assert abs(np.corrcoef(a, b)[0, 1]) < 5e-3 * 5  # components
    assert abs(np.corrcoef(z[:-1, :, 0].ravel(), z[1:, :, 0].ravel())[0, 1]) < 0.03  # neighbouring trials
    assert abs(np.corrcoef(z[:, :-1, 0].ravel(), z[:, 1:, 0].ravel())[0, 1]) < 0.03  # neighbouring steps


def test_determinism_and_order_independence():
    a = C.trial_normals(7, [3, 9], 0, 50, 3)
    b = C.trial_normals(7, [9, 3], 20, 30, 3)
    np.testing.assert_array_equal(a[[1, 0], 20:], b)
    assert not np.array_equal(C.trial_normals(8, [3], 0, 50, 3), a[:1])


def test_scalar_compiled_matches_numpy():
    @numba.njit
    def draw(k0, k1, count):
        out = np.empty(count)
        for i in range(count):
            out[i] = C.standard_normal(k0, k1, u(i))
        return out

    k = C.trial_keys(2, [11])[0]
    np.testing.assert_array_equal(draw(k[0], k[1], 20_000), C.standard_normals(k[0], k[1], np.arange(20_000)))
