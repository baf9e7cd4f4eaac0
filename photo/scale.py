"""Image scale (px per mm in the focal plane): a checkerboard, or the pattern's
known central-crease length."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["Checkerboard", "parse_checkerboard", "find_checkerboard"]


@dataclass(frozen=True)
class Checkerboard:
    """A detected calibration board.

    Attributes
    ----------
    corners : (rows * cols, 2) float ndarray
        Inner corners, px (OpenCV order: row by row).
    px_per_mm : float
        Median adjacent-corner distance over the square size.
    spread : float
        Relative standard deviation of the adjacent-corner distances (perspective
        or a bad detection shows up here).
    mask : (H, W) bool ndarray
        The board and its margin (to exclude from the sheet's segmentation).
    """

    corners: np.ndarray
    px_per_mm: float
    spread: float
    mask: np.ndarray


#: Most inner corners per side of a --checkerboard (OpenCV takes int patternSize).
MAX_CORNERS = 1000


def parse_checkerboard(text: str) -> tuple[int, int, float]:
    """Parse ``COLSxROWS:SQUARE_MM`` (inner corners, as OpenCV's patternSize).

    Raises
    ------
    ValueError
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*:\s*([0-9.eE+-]+)\s*", text or "")
    if not m:
        raise ValueError(f"--checkerboard must look like 6x4:10 (inner corners COLSxROWS, square mm), got {text!r}")
    cols, rows, sq = int(m.group(1)), int(m.group(2)), float(m.group(3))
    if cols > MAX_CORNERS or rows > MAX_CORNERS:  # OpenCV cannot parse such a pattern size (exit 3 before)
        raise ValueError(f"--checkerboard counts inner corners, at most {MAX_CORNERS} per side, got {text!r}")
    if cols < 2 or rows < 2 or not (sq > 0 and math.isfinite(sq)):
        raise ValueError(f"--checkerboard needs at least 2x2 inner corners and a positive square size, got {text!r}")
    return cols, rows, sq


def find_checkerboard(grey: np.ndarray, cols: int, rows: int, square_mm: float) -> Checkerboard | None:
    """Detect a checkerboard's inner corners to sub-pixel precision.

    Parameters
    ----------
    grey : (H, W) float ndarray, 0..1
    cols, rows : int
        Inner corners (OpenCV's patternSize).
    square_mm : float

    Returns
    -------
    Checkerboard or None when not found.

    Notes
    -----
    ``cv2.findChessboardCornersSB`` (the sector-based detector, more accurate than the
    classic one) is tried on a downscaled copy first for speed, then the corners are
    refined at full resolution by ``cv2.cornerSubPix``.
    """
    g8 = np.clip(grey * 255.0, 0, 255).astype(np.uint8)
    H, W = g8.shape
    s = min(1.0, 2000.0 / max(H, W))
    small = cv2.resize(g8, (round(W * s), round(H * s)), interpolation=cv2.INTER_AREA) if s < 1 else g8
    ok, corners = cv2.findChessboardCornersSB(small, (cols, rows), flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not ok:
        ok, corners = cv2.findChessboardCorners(small, (cols, rows),
                                                flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not ok:
            return None
    corners = corners.reshape(-1, 2).astype(np.float32) / s
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
    win = max(3, int(0.25 * np.median(np.linalg.norm(np.diff(corners.reshape(rows, cols, 2), axis=1), axis=2))))
    corners = cv2.cornerSubPix(g8, corners.reshape(-1, 1, 2), (win, win), (-1, -1), crit).reshape(-1, 2)
    G = corners.reshape(rows, cols, 2).astype(float)
    d = np.concatenate([np.linalg.norm(np.diff(G, axis=1), axis=2).ravel(),
                        np.linalg.norm(np.diff(G, axis=0), axis=2).ravel()])
    pxmm = float(np.median(d)) / square_mm
    spread = float(np.std(d) / np.mean(d))
    # Board region: inner-corner hull grown by 1.6 squares (outer squares and border).
    hull = cv2.convexHull(corners.astype(np.float32))[:, 0, :]
    c = hull.mean(axis=0)
    sq_px = float(np.median(d))
    grown = c + (hull - c) * (1 + 1.6 * sq_px / np.maximum(np.linalg.norm(hull - c, axis=1, keepdims=True), 1))
    mask = np.zeros((H, W), np.uint8)
    cv2.fillPoly(mask, [np.round(grown).astype(np.int32)], 1)
    return Checkerboard(corners=corners.astype(float), px_per_mm=pxmm, spread=spread, mask=mask.astype(bool))
