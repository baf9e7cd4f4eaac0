"""Loading photos: PNG, JPEG, TIFF, 8 or 16 bit, grey or colour, EXIF orientation.

Pillow reads the file and applies the EXIF orientation (``ImageOps.exif_transpose``)
so that the array is the picture as the photographer saw it; OpenCV's
``IMREAD_UNCHANGED`` would silently ignore the orientation tag.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Photo", "load_image", "as_grey", "MAX_PIXELS"]

#: Refuse images larger than this (decompression bombs; 200 MP).
MAX_PIXELS = 200_000_000


@dataclass(frozen=True)
class Photo:
    """A loaded photo.

    Attributes
    ----------
    grey : (H, W) float32 ndarray
        Luminance scaled to 0..1.
    bit_depth : int
        8 or 16 (bits per channel of the file).
    exif_rotated : bool
        True when an EXIF orientation tag was applied.
    path : Path
    """

    grey: np.ndarray
    bit_depth: int
    exif_rotated: bool
    path: Path

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) in px."""
        return self.grey.shape


def load_image(path) -> Photo:
    """Read an image file as a float luminance array.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Photo

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a readable image, empty, truncated, or larger than ``MAX_PIXELS``.
    """
    from PIL import Image, ImageOps, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    Image.MAX_IMAGE_PIXELS = MAX_PIXELS
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                w, h = im.size
                if w * h > MAX_PIXELS:
                    raise ValueError(f"{path}: {w}x{h} px is larger than {MAX_PIXELS // 1_000_000} MP")
                orient = im.getexif().get(0x0112, 1)
                im.load()
                im = ImageOps.exif_transpose(im)
                mode = im.mode
                arr = np.asarray(im)
    except (UnidentifiedImageError, OSError, SyntaxError, Image.DecompressionBombError,
            Image.DecompressionBombWarning) as exc:
        raise ValueError(f"{path}: not a readable image ({exc})") from None
    if arr.size == 0:
        raise ValueError(f"{path}: empty image")
    bit_depth = 16 if arr.dtype in (np.uint16, np.int32, np.uint32) or mode.startswith("I;16") else 8
    a = arr.astype(np.float32)
    if a.ndim == 3:
        if a.shape[2] == 4:
            a = a[..., :3]
        if a.shape[2] == 3:
            a = a @ np.array([0.299, 0.587, 0.114], np.float32)  # ITU-R BT.601 luma
        else:
            a = a[..., 0]
    if mode in ("I", "I;16", "I;16B", "I;16L", "I;16N") or bit_depth == 16:
        top = 65535.0
    elif mode == "F":
        top = max(float(np.nanmax(a)), 1e-12)
    elif mode == "1":
        top = 1.0
    else:
        top = 255.0
    grey = np.clip(a / top, 0.0, 1.0).astype(np.float32)
    if not np.all(np.isfinite(grey)):
        raise ValueError(f"{path}: image contains NaN or inf")
    return Photo(grey=grey, bit_depth=bit_depth, exif_rotated=orient not in (1, None), path=path)


def as_grey(img: np.ndarray) -> np.ndarray:
    """Luminance 0..1 (float32) of an 8/16-bit grey or colour array."""
    a = np.asarray(img)
    top = 65535.0 if a.dtype == np.uint16 else (255.0 if a.dtype == np.uint8 else 1.0)
    g = a.astype(np.float32) / top
    if g.ndim == 3:
        g = g[..., :3] @ np.array([0.299, 0.587, 0.114], np.float32)
    return g
