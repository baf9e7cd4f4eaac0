import math

import numpy as np
import pytest

from accordion.pattern import Pattern


def test_paper_defaults_and_geometry():
    p = Pattern(N=13, l=60.0, w=14.3)
    assert p.S0 == pytest.approx(0.3)  # 3 t
    assert p.sheet_size == (120.0, pytest.approx(14 * 14.3))
    assert p.central_crease_length == pytest.approx(14 * 14.3)
    assert p.psi0_deg == pytest.approx(90.0)
    V = p.vertices()
    assert V.shape == (13, 2)
    assert np.allclose(V[:, 0], 0) and np.allclose(np.diff(V[:, 1]), 14.3)
    # B = E t^3 / 12 (1 - nu^2) with E = 4 GPa = 4000 N/mm^2, t = 0.1 mm
    assert p.bending_modulus == pytest.approx(4000 * 1e-3 / (12 * (1 - 0.16)))
    assert p.crease_stiffness == pytest.approx(p.bending_modulus / 0.6)


def test_assignment_fig1a_alternates_and_switches_across_centre():
    p = Pattern(N=6, l=30.0, w=10.0)
    cs = p.creases()
    assert cs[0].kind == "central" and cs[0].assignment == "M" and cs[0].length == pytest.approx(70)
    trans = cs[1:]
    assert len(trans) == 12
    for i in range(1, 7):
        left = p.transverse_assignment(i, "left")
        right = p.transverse_assignment(i, "right")
        assert left != right  # switches across the central crease
        if i > 1:
            assert left != p.transverse_assignment(i - 1, "left")  # alternates
        # Maekawa at each vertex: M - V = 2 (central crease counts twice)
        m = 2 + (left == "M") + (right == "M")
        v = (left == "V") + (right == "V")
        assert m - v == 2
    assert all(c.length == pytest.approx(30.0) for c in trans)


def test_from_mm_deg_and_to_dict_roundtrip():
    p = Pattern.from_mm_deg(9, 20.0, 20.0, t_mm=0.1, E_GPa=4, psi0_deg=120)
    d = p.to_dict()
    assert d["psi0_deg"] == pytest.approx(120) and d["E_GPa"] == pytest.approx(4)
    assert p.psi0 == pytest.approx(math.radians(120))


@pytest.mark.parametrize(
    "kw,msg",
    [
        (dict(N=0, l=10, w=10), "N must be >= 1"),
        (dict(N=2.5, l=10, w=10), "N must be an integer"),
        (dict(N=3, l=-1, w=10), "l must be"),
        (dict(N=3, l=10, w=float("nan")), "w must be"),
        (dict(N=3, l=10, w=10, nu=0.5), "nu"),
        (dict(N=3, l=10, w=10, psi0=0.0), "psi0"),
        (dict(N=3, l=10, w=10, psi0=4.0), "psi0"),
        (dict(N=3, l=10, w=10, t=20.0), "t = 20"),
        (dict(N=3, l=10, w=10, S0=6.0), "narrower"),
    ],
)
def test_validation_messages(kw, msg):
    with pytest.raises(ValueError, match=msg):
        Pattern(**kw)


def test_frozen_and_replace_revalidates():
    p = Pattern(N=3, l=10, w=10)
    with pytest.raises(AttributeError):
        p.N = 4
    with pytest.raises(ValueError):
        p.replace(N=0)
    assert p.replace(l=20).l == 20
