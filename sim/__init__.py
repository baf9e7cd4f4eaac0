"""Elastic-shell simulator of the curved accordion (issue 3: ``simulate-accordion``).

Pipeline: :mod:`sim.mesh` -> :mod:`sim.membrane`, :mod:`sim.plate`, :mod:`sim.bending`,
:mod:`sim.hinge` -> :mod:`sim.assembly` (+ :mod:`sim.boundary`) -> :mod:`sim.newton`,
:mod:`sim.protocol` -> :mod:`sim.simulate` -> :mod:`sim.observables`, :mod:`sim.regime` ->
:mod:`sim.export`, :mod:`sim.cli`.  See docs/sim.md.
"""

from .newton import NewtonResult, newton
from .simulate import SimResult, make_model, simulate

__all__ = ["simulate", "make_model", "SimResult", "newton", "NewtonResult"]
