import pytest

from photo.synthetic import PhotoCase, make_photo_case


@pytest.fixture(scope="session")
def basic_case():
    case = PhotoCase(N=13, w_mm=14.3, arc_deg=80, R_over_l=2.0, width=1200, height=900, noise=2.0,
                     blur_px=1.0, seed=3)
    img, truth = make_photo_case(case)
    return case, img, truth
