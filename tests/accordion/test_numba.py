"""accordion._numba.call_sized: same results on either thread count, the count restored."""

import numpy as np
import pytest

from accordion import _numba
from accordion._numba import call_sized, nb
from sim._kernels import fold_angle_kernel


def test_call_sized_gives_the_kernel_result_on_both_thread_counts_and_restores_the_count():
    rng = np.random.default_rng(0)
    X = [rng.normal(size=(40, 3)) for _ in range(4)]
    ref = fold_angle_kernel(*X, 1.0, 2)
    before = nb.get_num_threads()
    key = ("test", 2)
    _numba._STATS.pop(key, None)
    for _ in range(2 * _numba._PROBE_EVERY + 3):
        out = call_sized(fold_angle_kernel, 40, 10_000, *X, 1.0, 2, key=key)
        for a, b in zip(out, ref, strict=True):
            np.testing.assert_array_equal(a, b)
        assert nb.get_num_threads() == before
    one, many, count = _numba._STATS[key]
    assert count[0] == 2 * _numba._PROBE_EVERY + 3
    if before > 1:  # both choices were timed (one thread only: nothing to choose)
        assert 1 <= len(one) <= _numba._SAMPLES and 1 <= len(many) <= _numba._SAMPLES


def test_call_sized_restores_the_thread_count_when_the_kernel_raises():
    before = nb.get_num_threads()

    def boom():
        raise RuntimeError("x")

    key = ("boom", 1)
    _numba._STATS[key] = ([], [1.0], [0])  # next call: the one-thread choice
    with pytest.raises(RuntimeError):
        call_sized(boom, 1, 10, key=key)
    assert nb.get_num_threads() == before
