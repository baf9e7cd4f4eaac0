import pytest

from sim.protocol import folding_stages, substages


def test_paper_protocol_20_percent_steps():
    st = folding_stages(5)
    assert st[0] == (0.2, 0.0) and st[1] == (0.2, 0.2) and st[-1] == (1.0, 1.0)
    assert len(st) == 10
    for a, b in zip(st[:-1], st[1:], strict=True):  # one family moves at a time, by 20%
        assert sorted([round(b[0] - a[0], 12), round(b[1] - a[1], 12)]) == [0.0, 0.2]


def test_substages_end_at_target():
    assert substages((0.2, 0.0), (0.2, 0.2), 2)[-1] == pytest.approx((0.2, 0.2))
