"""3D scans of folded accordions -> APSS curvature map, crease, R (issue 6: analyze-scan).

Pipeline, one module per step: :mod:`scan.io` (read, clean, keep the input order) ->
:mod:`scan.register` (several partial scans) -> :mod:`scan.apss` (APSS curvature, MeshLab's
filter conventions) -> :mod:`scan.trust` (boundary mask) -> :mod:`scan.crease` (central
crease polyline) -> ``accordion.measure.measure_crease`` (R, vertices, Eq. 1) ->
:mod:`scan.output` (curvature.ply, curvature.png); :mod:`scan.cli` is the command.
Test geometry: :mod:`scan.surfaces` (analytic, exact curvatures), :mod:`scan.synthetic`
(generated accordion scans).
"""

from .apss import Curvature, apss_curvature, point_radii
from .crease import CreaseTrace, extract_crease
from .io import CleanScan, RawScan, ScanFormatError, clean_scan, load_scan, to_input_order
from .trust import trusted_mask

__all__ = [
    "Curvature",
    "apss_curvature",
    "point_radii",
    "CreaseTrace",
    "extract_crease",
    "RawScan",
    "CleanScan",
    "ScanFormatError",
    "load_scan",
    "clean_scan",
    "to_input_order",
    "trusted_mask",
]
