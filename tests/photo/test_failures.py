"""Photos the tool must refuse (exit 3 with a reason), never answer wrongly."""

import numpy as np
import pytest

from photo.analyze import PhotoOptions, analyze_photo
from photo.io import as_grey as to_grey
from photo.synthetic import PhotoCase, Scene, SideCamera, make_photo_case, render_side_photo


def _empty_scene(**kw):
    img, _ = render_side_photo(np.zeros((3, 3)), np.zeros((0, 3), int), np.array([[0, 0, 0.0], [1, 0, 0], [2, 0, 0]]),
                               np.zeros((0, 3)), SideCamera(width=800, height=600), Scene(**kw))
    return to_grey(img)


def test_no_sheet():
    res = analyze_photo(_empty_scene(draw_table=False))
    assert not res and ("no object" in res.message or "no distinct" in res.message)


def test_pure_noise():
    rng = np.random.default_rng(0)
    res = analyze_photo(rng.uniform(0, 1, (600, 800)).astype(np.float32))
    assert not res


def test_two_objects():
    case = PhotoCase(width=1200, height=900, seed=1)
    img, truth = make_photo_case(case)
    g = to_grey(img)
    # paste a second copy of the sheet's region side by side
    h, w = g.shape
    both = np.concatenate([g, g], axis=1)
    res = analyze_photo(both, PhotoOptions(N=case.N, w_mm=case.w_mm))
    assert not res and "two objects" in res.message


def test_extreme_blur():
    case = PhotoCase(width=1000, height=750, blur_px=30.0, seed=2)
    img, _ = make_photo_case(case)
    res = analyze_photo(to_grey(img), PhotoOptions(N=case.N, w_mm=case.w_mm))
    assert not res
    assert "blur" in res.message or "no distinct" in res.message or "corners" in res.message


def test_crease_cut_by_frame():
    case = PhotoCase(width=1200, height=900, seed=4)
    img, _ = make_photo_case(case)
    g = to_grey(img)[:, 300:]  # crop the left end of the sheet away
    res = analyze_photo(g, PhotoOptions(N=case.N, w_mm=case.w_mm))
    assert not res and ("frame" in res.message or "border" in res.message or "corners" in res.message)


@pytest.mark.parametrize("shape", [(8, 8), (10, 5000)])
def test_tiny_images(shape):
    assert not analyze_photo(np.zeros(shape, np.float32))
