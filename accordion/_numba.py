"""numba, configured once for every kernel of the package (scan._apss_kernel, sim._kernels).

TBB here is too old and numba warns about it at the first parallel call; the OpenMP or
workqueue layers are enough for the flat ``prange`` loops the kernels use.  An explicit
``NUMBA_THREADING_LAYER`` in the environment wins.
"""

from __future__ import annotations

import os
import time

import numba as nb

if "NUMBA_THREADING_LAYER" not in os.environ:
    nb.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

__all__ = ["nb", "call_sized"]


def call_sized(kernel, n_items: int, min_items: int, *args, key=None):
    """``kernel(*args)`` on all threads or on the calling thread alone, whichever has been
    faster for this kernel lately, when it loops over fewer than ``min_items`` elements.

    A parallel region waits for every thread to be scheduled.  Measured on this 2-core
    machine (2026-12-13, the sim kernels on the N=13 l=60 w=14.3 medium model, 516-2520
    elements): idle, two threads are ~1.8x faster than one even at 100 elements; with other
    processes running, each call took 4-8 ms on two threads whatever its size, against
    0.1-1.7 ms on one (a medium folding 4-19 s instead of 2.5 s).  Neither choice is right
    for both, so small calls are timed: the last ``_SAMPLES`` times per element of each
    choice are kept per kernel (``key``, default the kernel and ``min_items``), the faster
    median wins and the other is tried again every ``_PROBE_EVERY`` calls.  At or above
    ``min_items`` (where one thread needs about 2 ms) the parallel loop always runs.  The
    bookkeeping costs ~2 us per call, a switch of thread count ~3 us.
    """
    if n_items >= min_items:
        return kernel(*args)
    old = nb.get_num_threads()
    if old == 1:
        return kernel(*args)
    st = _STATS.setdefault((kernel, min_items) if key is None else key, ([], [], [0]))
    one, many, count = st
    count[0] += 1
    if not one or not many:
        single = not one
    else:
        single = sorted(one)[len(one) // 2] <= sorted(many)[len(many) // 2]
        if count[0] % _PROBE_EVERY == 0:
            single = not single
    t = time.perf_counter()
    if single:
        nb.set_num_threads(1)
        try:
            out = kernel(*args)
        finally:
            nb.set_num_threads(old)
    else:
        out = kernel(*args)
    samples = one if single else many
    samples.append((time.perf_counter() - t) / max(n_items, 1))
    if len(samples) > _SAMPLES:
        del samples[0]
    return out


_SAMPLES = 5
_PROBE_EVERY = 32
_STATS: dict = {}
