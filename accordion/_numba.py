"""numba, configured once for every kernel of the package (scan._apss_kernel, sim._kernels).

TBB here is too old and numba warns about it at the first parallel call; the OpenMP or
workqueue layers are enough for the flat ``prange`` loops the kernels use.  An explicit
``NUMBA_THREADING_LAYER`` in the environment wins.
"""

from __future__ import annotations

import os

import numba as nb

if "NUMBA_THREADING_LAYER" not in os.environ:
    nb.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

__all__ = ["nb"]
