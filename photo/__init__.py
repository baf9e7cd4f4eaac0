"""Side photos of folded accordions -> central crease, vertices, R (issue: analyze-photo)."""

__all__: list[str] = []
