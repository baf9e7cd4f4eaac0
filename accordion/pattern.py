"""The curved-accordion crease pattern (Jules, Lechenault & Adda-Bedia, Fig. 1a).

Geometry and units
------------------
Lengths are in millimetres, the Young modulus in MPa (N/mm^2, so energies come out
in N mm = mJ), angles in radians inside the code.  The flat sheet lies in the plane
z = 0 with

* x across the sheet, from -l (left free edge) to +l (right free edge);
* y along the central crease, from 0 to (N+1) w.

The central crease is the line x = 0.  Transverse crease i (i = 1..N) is the line
y = i w; it is split by the central crease into a left half (x < 0) and a right half
(x > 0).  The N vertices are the points (0, i w).

Mountain/valley assignment (Fig. 1a): the central crease is a mountain; each
transverse crease alternates its direction from one crease to the next and
switches direction when crossing the central crease.  We fix the (otherwise
arbitrary) mirror choice as: the left half of crease i is a valley for odd i and a
mountain for even i, the right half the opposite.  Every vertex then carries three
mountains and one valley (the two central-crease halves plus one transverse half),
satisfying Maekawa's theorem M - V = 2.  "Mountain" is seen from +z: the crease
rises towards +z when folded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

__all__ = ["Crease", "Pattern"]


@dataclass(frozen=True)
class Crease:
    """One straight crease segment of the pattern.

    Attributes
    ----------
    kind : {'central', 'transverse'}
    index : int
        0 for the central crease; 1..N for transverse creases.
    side : {'centre', 'left', 'right'}
        Which half of a transverse crease ('centre' for the central crease).
    start, end : (2,) tuple of float, mm
        End points in the flat sheet's (x, y) frame.
    assignment : {'M', 'V'}
        Mountain or valley, as seen from +z.
    """

    kind: str
    index: int
    side: str
    start: tuple[float, float]
    end: tuple[float, float]
    assignment: str

    @property
    def length(self) -> float:
        """Length of the segment in mm."""
        return math.dist(self.start, self.end)

    @property
    def sign(self) -> int:
        """+1 for a mountain, -1 for a valley."""
        return 1 if self.assignment == "M" else -1


@dataclass(frozen=True)
class Pattern:
    """Parameters of a curved accordion, validated on construction.

    Parameters
    ----------
    N : int
        Number of transverse creases, >= 1.
    l : float
        Face length along the transverse creases, mm.  The sheet is 2 l wide.
    w : float
        Face width along the central crease, mm.
    t : float
        Sheet thickness, mm (default 0.1, the paper's mylar).
    E : float
        Young modulus, MPa (default 4000, i.e. 4 GPa).
    nu : float
        Poisson ratio, -1 < nu < 0.5 (default 0.4).
    psi0 : float
        Rest (opening) angle of every crease, radians, 0 < psi0 <= pi; pi is flat
        (default pi/2, the paper's value).
    S0 : float or None
        Half-width of a crease, mm; None means 3 t (the paper's choice).

    Raises
    ------
    ValueError
        With a message naming the offending parameter.

    Examples
    --------
    >>> p = Pattern(N=13, l=60.0, w=14.3)
    >>> p.sheet_size
    (120.0, 200.20000000000002)
    """

    N: int
    l: float
    w: float
    t: float = 0.1
    E: float = 4000.0
    nu: float = 0.4
    psi0: float = math.pi / 2
    S0: float | None = field(default=None)

    def __post_init__(self) -> None:
        if isinstance(self.N, bool) or not isinstance(self.N, (int, np.integer)):
            raise ValueError(f"N must be an integer number of transverse creases, got {self.N!r}")
        if self.N < 1:
            raise ValueError(f"N must be >= 1 (number of transverse creases), got {self.N}")
        object.__setattr__(self, "N", int(self.N))
        for name in ("l", "w", "t", "E"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a finite positive number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not _is_real(self.nu) or not (-1.0 < self.nu < 0.5):
            raise ValueError(f"nu (Poisson ratio) must lie in (-1, 0.5), got {self.nu!r}")
        if not _is_real(self.psi0) or not (0.0 < self.psi0 <= math.pi):
            raise ValueError(
                "psi0 (rest angle, radians) must lie in (0, pi]; pi is a flat sheet, "
                f"got {self.psi0!r} ({math.degrees(self.psi0) if _is_real(self.psi0) else '?'} deg)"
            )
        S0 = 3.0 * self.t if self.S0 is None else self.S0
        if not _is_real(S0) or not math.isfinite(S0) or S0 <= 0:
            raise ValueError(f"S0 (crease half-width) must be a finite positive number, got {S0!r}")
        object.__setattr__(self, "S0", float(S0))
        object.__setattr__(self, "nu", float(self.nu))
        object.__setattr__(self, "psi0", float(self.psi0))
        if self.t >= min(self.l, self.w):
            raise ValueError(
                f"t = {self.t} mm must be smaller than l = {self.l} and w = {self.w} mm (thin sheet)"
            )
        if 2 * self.S0 >= min(self.l, self.w):
            raise ValueError(
                f"the creases (width 2 S0 = {2 * self.S0} mm) must be narrower than the faces "
                f"(l = {self.l}, w = {self.w} mm)"
            )

    # ---------------------------------------------------------------- constructors
    @classmethod
    def from_mm_deg(
        cls,
        N: int,
        l_mm: float,
        w_mm: float,
        t_mm: float = 0.1,
        E_GPa: float = 4.0,
        nu: float = 0.4,
        psi0_deg: float = 90.0,
        S0_mm: float | None = None,
    ) -> Pattern:
        """Build a pattern from the command-line units (mm, GPa, degrees)."""
        if not _is_real(psi0_deg) or not _is_real(E_GPa):
            raise ValueError("psi0_deg and E_GPa must be numbers")
        return cls(
            N=N, l=l_mm, w=w_mm, t=t_mm, E=E_GPa * 1e3, nu=nu, psi0=math.radians(psi0_deg), S0=S0_mm
        )

    def replace(self, **changes) -> Pattern:
        """Return a copy with some fields changed (validated again)."""
        return replace(self, **changes)

    # ---------------------------------------------------------------- derived sizes
    @property
    def sheet_size(self) -> tuple[float, float]:
        """(width along x, length along y) of the flat sheet, mm: (2 l, (N+1) w)."""
        return (2.0 * self.l, (self.N + 1) * self.w)

    @property
    def central_crease_length(self) -> float:
        """Length of the central crease, (N+1) w, mm."""
        return (self.N + 1) * self.w

    @property
    def hole_radius(self) -> float:
        """Radius of the holes the paper's FEM cuts at the vertices, sqrt(2) S0, mm
        (supplementary materials; ``simulate-accordion --holes``)."""
        return math.sqrt(2.0) * self.S0

    @property
    def psi0_deg(self) -> float:
        """Rest angle in degrees."""
        return math.degrees(self.psi0)

    @property
    def bending_modulus(self) -> float:
        """Plate bending stiffness B = E t^3 / (12 (1 - nu^2)), N mm."""
        return self.E * self.t**3 / (12.0 * (1.0 - self.nu**2))

    @property
    def crease_stiffness(self) -> float:
        """Crease torsional stiffness per unit length k = B / (2 S0), N (N mm / mm / rad).

        A crease of width 2 S0 whose material has bending stiffness B, bent uniformly
        by a total angle dpsi, stores B/2 (dpsi / 2S0)^2 2S0 per unit length, that is
        (k/2) dpsi^2 with k = B / (2 S0).
        """
        return self.bending_modulus / (2.0 * self.S0)

    @property
    def symmetric_half(self) -> bool:
        """True when N is odd, so that crease (N+1)/2 is a mirror plane of the pattern."""
        return self.N % 2 == 1

    # ---------------------------------------------------------------- geometry
    def vertices(self) -> np.ndarray:
        """Vertex positions in the flat sheet.

        Returns
        -------
        (N, 2) float ndarray, mm
            (x, y) of the N crossings of the central crease with the transverse creases.
        """
        y = self.w * np.arange(1, self.N + 1, dtype=float)
        return np.column_stack([np.zeros_like(y), y])

    def transverse_assignment(self, index: int, side: str) -> str:
        """'M' or 'V' for the given half of transverse crease `index` (1..N)."""
        if not 1 <= index <= self.N:
            raise ValueError(f"transverse crease index must be in 1..{self.N}, got {index}")
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        left_is_valley = index % 2 == 1
        is_valley = left_is_valley if side == "left" else not left_is_valley
        return "V" if is_valley else "M"

    def creases(self) -> list[Crease]:
        """All crease segments of Fig. 1a.

        Returns
        -------
        list of Crease
            The central crease first (one segment from y = 0 to (N+1) w), then for each
            transverse crease i = 1..N its left and right halves, each running from
            the central crease outwards to the free edge.
        """
        L = self.central_crease_length
        out = [Crease("central", 0, "centre", (0.0, 0.0), (0.0, L), "M")]
        for i in range(1, self.N + 1):
            y = i * self.w
            out.append(Crease("transverse", i, "left", (0.0, y), (-self.l, y),
                              self.transverse_assignment(i, "left")))
            out.append(Crease("transverse", i, "right", (0.0, y), (self.l, y),
                              self.transverse_assignment(i, "right")))
        return out

    def to_dict(self) -> dict:
        """Parameters in interface units (mm, GPa, degrees) for JSON."""
        return {
            "N": self.N,
            "l_mm": self.l,
            "w_mm": self.w,
            "t_mm": self.t,
            "E_GPa": self.E / 1e3,
            "nu": self.nu,
            "psi0_deg": self.psi0_deg,
            "S0_mm": self.S0,
        }


def _is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
