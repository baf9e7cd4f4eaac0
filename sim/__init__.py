"""Bar-and-hinge / discrete-shell simulator of the curved accordion (issue: simulate-accordion)."""

__all__: list[str] = []
