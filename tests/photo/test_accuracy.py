"""analyze_photo against the ground truth of generated photos (no lens distortion).

24 varied images (photo.synthetic.varied_cases, seed 1) of 2400 x 1800 px: N 9-22,
R/l 0.5-20, arch and bowl, noise 0-8 grey levels (0-3 on transparent sheets), blur
0-2 px, rolls of +-10 deg, JPEG, 16 bit.  Truth R: the geometric best-fit circle of
the densely sampled true crease (the paper's definition).  Measured on all 24:
median |dR|/R 0.031%, worst 0.14% over the 23 analysed; opaque turning angles
median 0.087 deg, max 0.45 deg; of the 4 transparent sheets 1 is refused (exit 3)
and the others' angles reach 2.2 deg; none answered wrongly in R.
At 1200 x 900 px the angles degrade (max 0.9 deg at N = 22: 36 px per face).
"""

import numpy as np
import pytest

from photo.analyze import PhotoOptions, analyze_photo
from photo.io import as_grey as to_grey
from photo.synthetic import make_photo_case, varied_cases


@pytest.fixture(scope="module")
def varied_results():
    out = []
    for case in varied_cases(24, seed=1, size=(2400, 1800)):
        img, truth = make_photo_case(case)
        res = analyze_photo(to_grey(img), PhotoOptions(N=case.N, w_mm=case.w_mm))
        out.append((case, truth, res))
    return out


def test_R_accuracy_on_20_varied_images(varied_results):
    errs = []
    for case, truth, res in varied_results:
        if not res:
            assert case.transparent, f"an opaque sheet was refused: {res.message}"
            continue
        m = res.measurement
        errs.append(abs(m.R / truth["R_px"] - 1))
        # the sign convention: arch positive, bowl negative
        assert np.sign(m.curvature) == np.sign(truth["curvature_per_px"])
        assert len(m.turning_angles) == case.N
    assert len(errs) >= 20
    assert np.median(errs) <= 0.01
    assert np.max(errs) <= 0.03


def test_turning_angles_within_half_degree(varied_results):
    """Opaque sheets.  Transparent ones are not held to 0.5 deg: their faint edge
    (~30 grey levels) gave up to 2.2 deg (docs/photo.md); their R is still tested above."""
    errs = []
    for case, truth, res in varied_results:
        if res and not case.transparent:
            errs.append(np.abs(np.degrees(res.measurement.turning_angles) - truth["turning_angles_deg"]))
    errs = np.concatenate(errs)
    assert errs.max() < 0.5


def test_vertices_near_truth(basic_case):
    case, img, truth = basic_case
    res = analyze_photo(to_grey(img), PhotoOptions(N=case.N, w_mm=case.w_mm))
    V = res.measurement.vertices_2d
    d = np.linalg.norm(V - truth["vertices_px"], axis=1)
    # A vertex slides along the crease by ~sigma/sin(phi); 2 px at 6 deg kinks.
    assert np.median(d) < 2.0
