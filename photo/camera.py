"""Lens calibration from checkerboard photos (OpenCV's pinhole + radial/tangential
model) and undistortion of a photo before analysis.

The camera file is JSON: ``{"camera_matrix": 3x3, "dist_coeffs": [k1, k2, p1, p2,
k3], "image_size": [W, H], "rms_px": float, "n_images": int}``.  It is data only (no
pickle, no code).

References
----------
Zhang, Z. (2000). A flexible new technique for camera calibration. IEEE TPAMI 22,
1330-1334. doi:10.1109/34.888718
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = ["CameraModel", "calibrate", "load_camera", "undistort"]


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics and distortion of a camera.

    Attributes
    ----------
    camera_matrix : (3, 3) float ndarray, px
    dist_coeffs : (5,) float ndarray
    image_size : (2,) int, (W, H) px
    rms_px : float
        Re-projection error of the calibration.
    n_images : int
    """

    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    image_size: tuple[int, int]
    rms_px: float
    n_images: int

    def to_dict(self) -> dict:
        """JSON-ready camera file contents."""
        return {
            "camera_matrix": np.asarray(self.camera_matrix).tolist(),
            "dist_coeffs": np.asarray(self.dist_coeffs).ravel().tolist(),
            "image_size": [int(v) for v in self.image_size],
            "rms_px": float(self.rms_px),
            "n_images": int(self.n_images),
        }


def calibrate(greys: list[np.ndarray], cols: int, rows: int, square_mm: float) -> CameraModel:
    """Calibrate from photos of a checkerboard in several poses.

    Parameters
    ----------
    greys : list of (H, W) float ndarray, 0..1
        At least 3 views of the same size.
    cols, rows : int
        Inner corners.
    square_mm : float

    Returns
    -------
    CameraModel

    Raises
    ------
    ValueError
        Fewer than 3 views with a detected board, or images of different sizes.
    """
    from .scale import find_checkerboard

    sizes = {g.shape for g in greys}
    if len(sizes) != 1:
        raise ValueError(f"calibration images differ in size: {sorted(sizes)}")
    H, W = greys[0].shape
    obj = np.zeros((rows * cols, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_mm
    objpts, imgpts = [], []
    for g in greys:
        b = find_checkerboard(g, cols, rows, square_mm)
        if b is not None:
            objpts.append(obj)
            imgpts.append(b.corners.astype(np.float32).reshape(-1, 1, 2))
    if len(objpts) < 3:
        raise ValueError(f"the board ({cols}x{rows} inner corners) was found in {len(objpts)} of "
                         f"{len(greys)} images; at least 3 are needed")
    rms, K, dist, _, _ = cv2.calibrateCamera(objpts, imgpts, (W, H), None, None)
    return CameraModel(np.asarray(K), np.asarray(dist).ravel(), (W, H), float(rms), len(objpts))


def load_camera(path) -> CameraModel:
    """Read a camera file written by ``calibrate-camera``.

    Raises
    ------
    ValueError
        Malformed file.
    """
    try:
        d = json.loads(Path(path).read_text())
        K = np.asarray(d["camera_matrix"], float)
        dist = np.asarray(d["dist_coeffs"], float).ravel()
        size = tuple(int(v) for v in d["image_size"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a creaselab camera file ({exc})") from None
    if K.shape != (3, 3) or dist.size not in (4, 5, 8, 12, 14) or len(size) != 2 or not np.all(np.isfinite(K)):
        raise ValueError(f"{path}: camera_matrix must be 3x3 and dist_coeffs 4-14 numbers")
    return CameraModel(K, dist, size, float(d.get("rms_px", float("nan"))), int(d.get("n_images", 0)))


def undistort(grey: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Remove lens distortion (same camera matrix, so the scale is unchanged).

    Raises
    ------
    ValueError
        When the image size differs from the calibration's.
    """
    H, W = grey.shape
    if (W, H) != tuple(cam.image_size):
        raise ValueError(f"image is {W}x{H} px but the camera was calibrated at "
                         f"{cam.image_size[0]}x{cam.image_size[1]}")
    return cv2.undistort(grey.astype(np.float32), cam.camera_matrix, cam.dist_coeffs)
