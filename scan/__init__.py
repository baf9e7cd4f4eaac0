"""3D scans of folded accordions -> APSS curvature map, crease, R (issue: analyze-scan)."""

__all__: list[str] = []
