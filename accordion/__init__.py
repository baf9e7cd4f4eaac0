"""creaselab's shared domain core: the accordion pattern, curve and circle fits,
the crease measurement, result schema and command-line layer.

photo/, scan/, sim/ and compare/ all build on this package; nothing here imports
them.
"""

from .circle import CircleFit, fit_circle
from .measure import CreaseMeasurement, measure_crease
from .pattern import Crease, Pattern
from .plane import Plane, fit_plane
from .polyline import (
    Segmentation,
    arc_length,
    detect_vertices,
    kappa_discrete,
    resample,
    segment_polyline,
    turning_angles,
)

__all__ = [
    "Pattern",
    "Crease",
    "Plane",
    "fit_plane",
    "CircleFit",
    "fit_circle",
    "Segmentation",
    "arc_length",
    "resample",
    "turning_angles",
    "segment_polyline",
    "detect_vertices",
    "kappa_discrete",
    "CreaseMeasurement",
    "measure_crease",
]

__version__ = "0.1.0"
