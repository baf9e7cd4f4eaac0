"""Synthetic side photos of folded accordions with exact ground truth.

A triangle mesh (an idealised accordion from :mod:`accordion.synthetic`, or a
simulated state) is projected by a pinhole camera whose focal plane is the
crease's plane (Z = 0; the camera sits on the +Z axis), shaded (Lambert), drawn
over a backdrop and a table, and degraded: illumination gradient, vignetting,
background texture, blur, sensor noise, JPEG, in-plane rotation, barrel
distortion, and optionally a checkerboard in the focal plane beside the sheet.

Everything made here is SYNTHETIC; the truth returned with each image is what
the image was built from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from accordion.circle import fit_circle
from accordion.polyline import turning_angles

__all__ = ["SideCamera", "Scene", "render_side_photo"]


@dataclass(frozen=True)
class SideCamera:
    """Pinhole camera looking down -Z at the plane Z = 0 (the crease plane).

    Attributes
    ----------
    width, height : int
        Image size, px.
    px_per_mm : float
        Scale in the focal plane (f / distance).
    distance_mm : float
        Camera distance from the focal plane (perspective strength).
    center_mm : (2,) float
        Point of the focal plane (X, Y, mm) imaged at the image centre.
    roll_deg : float
        In-plane rotation of the image, degrees (counter-clockwise on screen).
    k1 : float
        Radial (barrel < 0) distortion coefficient of the normalised radius
        r = |x - c| / max(width, height).
    """

    width: int = 1600
    height: int = 1200
    px_per_mm: float = 6.0
    distance_mm: float = 600.0
    center_mm: tuple[float, float] = (0.0, 0.0)
    roll_deg: float = 0.0
    k1: float = 0.0

    def project(self, P: np.ndarray) -> np.ndarray:
        """Image coordinates (x right, y down, px) of 3D points (mm), before distortion."""
        P = np.asarray(P, dtype=float)
        s = self.px_per_mm * self.distance_mm / (self.distance_mm - P[:, 2])
        x = (P[:, 0] - self.center_mm[0]) * s
        y = -(P[:, 1] - self.center_mm[1]) * s
        a = math.radians(self.roll_deg)
        c, sn = math.cos(a), math.sin(a)
        # counter-clockwise on screen (y down) is a clockwise rotation in (x, y)
        xr = c * x + sn * y
        yr = -sn * x + c * y
        return np.column_stack([xr + self.width / 2, yr + self.height / 2])


@dataclass(frozen=True)
class Scene:
    """Lighting, backdrop and degradations of a synthetic photo.

    Grey levels are on a 0-255 scale; noise is the standard deviation of additive
    Gaussian sensor noise in grey levels; blur the Gaussian sigma in px.
    """

    backdrop: float = 60.0
    table: float = 110.0
    sheet_albedo: float = 220.0
    transparent: bool = False
    gradient: float = 30.0
    vignetting: float = 0.25
    texture: float = 6.0
    blur_px: float = 1.0
    noise: float = 2.0
    jpeg_quality: int | None = None
    bit_depth: int = 8
    color: bool = False
    light: tuple[float, float, float] = (-0.3, 0.5, 0.8)
    checkerboard: tuple[int, int, float] | None = None  # (inner cols, inner rows, square mm)
    checkerboard_at_mm: tuple[float, float] = (0.0, 0.0)
    draw_table: bool = True
    seed: int = 0
    extra_objects: tuple = field(default_factory=tuple)  # ((X, Y, radius_mm), ...) discs


def _board_squares(cols: int, rows: int, sq: float):
    """Dark squares of a board with cols x rows inner corners: (X, Y) corner arrays, mm,
    in the board's frame (X right, Y along the rows)."""
    for i in range(cols + 1):
        for j in range(rows + 1):
            if (i + j) % 2 == 0:
                yield np.array([i, i + 1, i + 1, i]) * sq, np.array([j, j, j + 1, j + 1]) * sq


def _draw_polys(canvas: np.ndarray, polys: list[np.ndarray], values: list[float], ss: int,
                aa: bool = False) -> None:
    # Image coordinates have pixel centres at integers, so image pixel i spans
    # [ss (i + 0.5) - ss/2, ...) in the supersampled canvas; OpenCV's fill treats
    # polygon coordinates as pixel corners (measured: an edge at x fills the pixels
    # from round(x)), hence canvas = (P + 0.5) ss.  The edge is quantised to 1/ss px.
    shift = 8
    for P, v in zip(polys, values, strict=True):
        Q = (np.asarray(P) + 0.5) * ss
        pts = np.round(Q * (1 << shift)).astype(np.int64).reshape(-1, 1, 2)
        if np.abs(pts).max() > 2**30:
            continue
        # No anti-aliasing by default: polygons sharing an edge (the two halves of the
        # sheet meet at the crease) would add their partial coverages and push that
        # edge outwards by a direction-dependent amount (measured: +-0.5 deg errors
        # in the turning angles).  Smoothness comes from supersampling instead.
        cv2.fillPoly(canvas, [pts.astype(np.int32)], float(v), lineType=cv2.LINE_AA if aa else cv2.LINE_8,
                     shift=shift)


def render_side_photo(
    vertices: np.ndarray,
    faces: np.ndarray,
    crease_points: np.ndarray,
    crease_vertices: np.ndarray,
    camera: SideCamera = SideCamera(),
    scene: Scene = Scene(),
) -> tuple[np.ndarray, dict]:
    """Render a side photo of a folded sheet.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
    faces : (m, 3) int ndarray
    crease_points : (k, 3) float ndarray, mm
        Dense samples of the true central crease (for the ground truth).
    crease_vertices : (N, 3) float ndarray, mm
        The true vertices.
    camera : SideCamera
    scene : Scene

    Returns
    -------
    image : (H, W) uint8 or uint16 ndarray, or (H, W, 3) when ``scene.color``
    truth : dict
        ``crease_px`` (k, 2), ``vertices_px``, ``R_px`` and ``R_mm`` (geometric
        best-fit circle of the dense true crease, the paper's definition),
        ``curvature_per_px`` (signed, + for an arch), ``turning_angles_deg``,
        ``px_per_mm`` (in the focal plane), ``checkerboard_corners_px``.
    """
    rng = np.random.default_rng(scene.seed)
    W, H = camera.width, camera.height
    ss = 4 if W * H <= 2.5e6 else (3 if W * H <= 6e6 else (2 if W * H <= 13e6 else 1))
    Ws, Hs = W * ss, H * ss
    yy, xx = np.mgrid[0:Hs, 0:Ws].astype(np.float32)
    xx /= ss
    yy /= ss
    # Backdrop with a gradient and low-frequency texture.
    img = scene.backdrop + scene.gradient * (xx / W - 0.5) + 0.5 * scene.gradient * (yy / H - 0.5)
    if scene.texture > 0:
        tex = rng.standard_normal((max(H // 16, 4), max(W // 16, 4))).astype(np.float32)
        tex = cv2.GaussianBlur(tex, (0, 0), 1.5)
        tex = cv2.resize(tex, (Ws, Hs), interpolation=cv2.INTER_CUBIC)
        img += scene.texture * tex / max(float(tex.std()), 1e-6)
    V = np.asarray(vertices, float)
    F = np.asarray(faces, int)
    # Table: below the lowest point of the sheet (it rests on its free edges).
    if scene.draw_table:
        y_table = float(V[:, 1].min())
        tl = camera.project(np.array([[-1e4, y_table, 0.0], [1e4, y_table, 0.0]]))
        # polygon from the table line to the bottom of the image (in rotated frame)
        d = tl[1] - tl[0]
        nrm = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        if nrm[1] < 0:
            nrm = -nrm
        big = 4 * max(W, H)
        poly = np.array([tl[0], tl[1], tl[1] + big * nrm, tl[0] + big * nrm])
        table_layer = np.zeros((Hs, Ws), np.float32)
        _draw_polys(table_layer, [poly], [1.0], ss)
        img = img * (1 - table_layer) + table_layer * (scene.table + 0.5 * scene.texture * 0)
        # a darker line where the table meets the backdrop
        _line = np.zeros((Hs, Ws), np.float32)
        cv2.line(_line, tuple(np.round((tl[0] + 0.5) * ss).astype(int)),
                 tuple(np.round((tl[1] + 0.5) * ss).astype(int)),
                 1.0, thickness=max(1, 2 * ss), lineType=cv2.LINE_AA)
        img -= 25.0 * _line
    # Extra objects (discs) for failure tests.
    for (X, Y, r) in scene.extra_objects:
        c = camera.project(np.array([[X, Y, 0.0]]))[0]
        cv2.circle(img, tuple(np.round((c + 0.5) * ss).astype(int)), int(r * camera.px_per_mm * ss), 230.0, -1,
                   lineType=cv2.LINE_AA)
    # Checkerboard in the focal plane.
    corners_px = None
    if scene.checkerboard is not None:
        cols, rows, sq = scene.checkerboard
        X0, Y0 = scene.checkerboard_at_mm
        border = sq * 0.6
        frame = np.array([[X0 - border, Y0 + border, 0], [X0 + (cols + 1) * sq + border, Y0 + border, 0],
                          [X0 + (cols + 1) * sq + border, Y0 - (rows + 1) * sq - border, 0],
                          [X0 - border, Y0 - (rows + 1) * sq - border, 0]])
        _draw_polys(img, [camera.project(frame)], [235.0], ss)
        polys = [camera.project(np.column_stack([X0 + X, Y0 - Y, np.zeros(4)]))
                 for X, Y in _board_squares(cols, rows, sq)]
        _draw_polys(img, polys, [25.0] * len(polys), ss)
        gi, gj = np.meshgrid(np.arange(1, cols + 1), np.arange(1, rows + 1))
        C3 = np.column_stack([X0 + gi.ravel() * sq, Y0 - gj.ravel() * sq, np.zeros(gi.size)])
        corners_px = camera.project(C3)
    # The sheet: painter's algorithm, far faces first, Lambert shading.
    L = np.asarray(scene.light, float)
    L /= np.linalg.norm(L)
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    n *= np.where(n[:, 2] < 0, -1.0, 1.0)[:, None]
    # Mostly diffuse light (a photographer's soft box): faces differ by up to 25%.
    shade = 0.75 + 0.25 * np.clip(n @ L, 0, 1)
    order = np.argsort(tri[:, :, 2].mean(axis=1))
    P2 = camera.project(V)
    sheet_layer = np.zeros((Hs, Ws), np.float32)
    value_layer = np.zeros((Hs, Ws), np.float32)
    polys = [P2[F[i]] for i in order]
    _draw_polys(value_layer, polys, [float(scene.sheet_albedo * shade[i]) for i in order], ss)
    _draw_polys(sheet_layer, polys, [1.0] * len(polys), ss)
    if scene.transparent:
        # mylar: mostly the background shows through, with a faint sheen
        sheet_val = 0.5 * img + 0.5 * value_layer
    else:
        sheet_val = value_layer
    img = img * (1 - sheet_layer) + sheet_layer * sheet_val
    if ss > 1:
        img = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
        sheet_layer = cv2.resize(sheet_layer, (W, H), interpolation=cv2.INTER_AREA)
    # Vignetting, blur, distortion, noise, quantisation.
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    r2 = ((xx - W / 2) ** 2 + (yy - H / 2) ** 2) / (0.25 * (W * W + H * H))
    img *= 1 - scene.vignetting * r2
    if scene.blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), scene.blur_px)
    if camera.k1 != 0:
        img = _distort(img, camera.k1)
    scale = 257.0 if scene.bit_depth == 16 else 1.0
    img = img * scale + scene.noise * scale * rng.standard_normal(img.shape).astype(np.float32)
    hi = 65535 if scene.bit_depth == 16 else 255
    img = np.clip(np.round(img), 0, hi).astype(np.uint16 if scene.bit_depth == 16 else np.uint8)
    if scene.color:
        tint = np.array([1.0, 0.97, 0.92])
        img = np.clip(img[..., None] * tint, 0, hi).astype(img.dtype)
    if scene.jpeg_quality is not None and scene.bit_depth == 8:
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(scene.jpeg_quality)])
        img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    # Ground truth in the (undistorted) image frame.
    cp = camera.project(np.asarray(crease_points, float))
    vp = camera.project(np.asarray(crease_vertices, float))
    fit = fit_circle(cp, ci="covariance")
    # free edges are below the crease before the roll: "towards" rotates with it
    a = math.radians(camera.roll_deg)
    towards = np.array([math.sin(a), math.cos(a)])
    curv = fit.signed_curvature(towards)
    poly = np.vstack([cp[:1], vp, cp[-1:]])
    ta = turning_angles(poly)
    chord = cp[-1] - cp[0]
    left = np.array([-chord[1], chord[0]])
    ta = ta * (1.0 if left @ towards >= 0 else -1.0)
    s_plane = camera.px_per_mm
    truth = {
        "synthetic": True,
        "crease_px": cp,
        "vertices_px": vp,
        "R_px": fit.radius,
        "curvature_per_px": curv,
        "R_mm": fit.radius / s_plane,
        "turning_angles_deg": np.degrees(ta),
        "px_per_mm": s_plane,
        "crease_length_px": float(np.sum(np.linalg.norm(np.diff(cp, axis=0), axis=1))),
        "checkerboard_corners_px": corners_px,
        "towards": towards,
        "sheet_mask": sheet_layer > 0.5,
    }
    return img, truth


def _distort(img: np.ndarray, k1: float) -> np.ndarray:
    """Apply barrel/pincushion distortion x_d = x_u (1 + k1 r_u^2) by inverse mapping."""
    H, W = img.shape[:2]
    s = float(max(W, H))
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    xd, yd = (xx - W / 2) / s, (yy - H / 2) / s
    rd = np.hypot(xd, yd)
    ru = rd.copy()
    for _ in range(20):  # solve rd = ru (1 + k1 ru^2) for ru
        ru = rd / (1 + k1 * ru * ru)
    f = np.where(rd > 0, ru / np.maximum(rd, 1e-12), 1.0)
    mx = (xd * f * s + W / 2).astype(np.float32)
    my = (yd * f * s + H / 2).astype(np.float32)
    return cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


@dataclass(frozen=True)
class PhotoCase:
    """Parameters of one generated side photo (see :func:`make_photo_case`)."""

    N: int = 13
    w_mm: float = 14.3
    arc_deg: float = 80.0
    R_over_l: float = 2.0
    bowl: bool = False
    width: int = 1600
    height: int = 1200
    fill: float = 0.7
    roll_deg: float = 0.0
    noise: float = 2.0
    blur_px: float = 1.0
    jpeg_quality: int | None = None
    transparent: bool = False
    bit_depth: int = 8
    k1: float = 0.0
    checkerboard: tuple[int, int, float] | None = None
    seed: int = 0


def make_photo_case(case: PhotoCase):
    """Render an idealised accordion photo for ``case``.

    Returns
    -------
    image : ndarray
    truth : dict
        As :func:`render_side_photo`, plus the case's pattern (N, w_mm, l_mm) and
        ``arc_deg``.
    """
    from accordion.synthetic import ideal_accordion_mesh

    L = (case.N + 1) * case.w_mm
    R = L / math.radians(case.arc_deg)
    l = R / case.R_over_l
    phi = 2 * math.asin(min(1.0, case.w_mm / (2 * R)))
    acc = ideal_accordion_mesh(case.N, case.w_mm, l, phi, bowl=case.bowl)
    V = acc.vertices
    lo, hi = V[:, :2].min(axis=0), V[:, :2].max(axis=0)
    size = hi - lo
    extra_w = 0.0
    if case.checkerboard is not None:
        cols, rows, sq = case.checkerboard
        extra_w = (cols + 2.4) * sq
    ppm = case.fill * min(case.width / (size[0] + extra_w * 1.15), case.height / max(size[1], 1e-9))
    ppm = min(ppm, case.fill * case.height / size[1]) if size[1] > 0 else ppm
    centre = ((lo[0] + hi[0] + extra_w * 1.1) / 2, (lo[1] + hi[1]) / 2)
    cam = SideCamera(width=case.width, height=case.height, px_per_mm=ppm, distance_mm=4000.0,
                     center_mm=centre, roll_deg=case.roll_deg, k1=case.k1)
    board_at = (hi[0] + 0.15 * extra_w, hi[1] if case.checkerboard is None else
                min(hi[1], lo[1] + (case.checkerboard[1] + 2.2) * case.checkerboard[2]))
    scene = Scene(noise=case.noise, blur_px=case.blur_px, jpeg_quality=case.jpeg_quality,
                  transparent=case.transparent, bit_depth=case.bit_depth, checkerboard=case.checkerboard,
                  checkerboard_at_mm=board_at, seed=case.seed,
                  sheet_albedo=150.0 if case.transparent else 220.0,
                  # mylar is photographed on a dark table, as one would in the lab
                  table=45.0 if case.transparent else 110.0)
    img, truth = render_side_photo(V, acc.faces, acc.crease.points, acc.crease.vertices, cam, scene)
    truth.update({"N": case.N, "w_mm": case.w_mm, "l_mm": l, "arc_deg": case.arc_deg, "bowl": case.bowl,
                  "R_over_l": case.R_over_l})
    return img, truth


def varied_cases(n: int, seed: int = 0, *, max_noise: float = 8.0, max_blur: float = 2.0,
                 size=(1600, 1200)) -> list[PhotoCase]:
    """``n`` varied cases: N 9-22, R/l 0.5-20 (log-uniform), arch and bowl, noise up
    to ``max_noise`` grey levels, blur up to ``max_blur`` px, rolls of +-10 deg, some
    JPEG, transparent and 16-bit images.  No lens distortion."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        out.append(PhotoCase(
            N=int(rng.integers(9, 23)),
            w_mm=float(rng.uniform(9, 20)),
            arc_deg=float(rng.uniform(30, 180)),
            R_over_l=float(np.exp(rng.uniform(math.log(0.5), math.log(20)))),
            bowl=bool(i % 2),
            width=size[0], height=size[1],
            roll_deg=float(rng.uniform(-10, 10)),
            # a transparent sheet (mylar) has ~30 grey levels of contrast: keep its noise low
            noise=float(rng.uniform(0, max_noise if i % 5 != 4 else min(max_noise, 3.0))),
            blur_px=float(rng.uniform(0, max_blur)),
            jpeg_quality=int(rng.integers(80, 96)) if i % 4 == 3 else None,
            transparent=(i % 5 == 4),
            bit_depth=16 if i % 7 == 6 else 8,
            seed=int(rng.integers(1 << 30)),
        ))
    return out


def render_checkerboard_view(
    cols: int,
    rows: int,
    square_mm: float,
    rotation: np.ndarray,
    offset_mm: np.ndarray,
    camera: SideCamera,
    *,
    noise: float = 1.0,
    blur_px: float = 0.8,
    seed: int = 0,
) -> np.ndarray:
    """A photo of a (possibly tilted) checkerboard, for lens-calibration tests.

    Parameters
    ----------
    cols, rows : int
        Inner corners.
    square_mm : float
    rotation : (3, 3) float ndarray
        Board orientation (applied about the board's centre).
    offset_mm : (3,) float ndarray
        Board centre in the camera's world frame (Z towards the camera).
    camera : SideCamera
        Its ``k1`` distorts the picture.

    Returns
    -------
    (H, W) uint8 ndarray
    """
    rng = np.random.default_rng(seed)
    W, H = camera.width, camera.height
    ss = 2
    img = np.full((H * ss, W * ss), 70.0, np.float32)
    c0 = np.array([(cols + 1) * square_mm / 2, (rows + 1) * square_mm / 2, 0.0])

    def world(X, Y):
        return (np.column_stack([X, Y, np.zeros_like(X)]) - c0) @ np.asarray(rotation).T + np.asarray(offset_mm)

    b = 0.7 * square_mm
    frame = world(np.array([-b, (cols + 1) * square_mm + b, (cols + 1) * square_mm + b, -b]),
                  np.array([-b, -b, (rows + 1) * square_mm + b, (rows + 1) * square_mm + b]))
    _draw_polys(img, [camera.project(frame)], [230.0], ss)
    polys = [camera.project(world(X, Y)) for X, Y in _board_squares(cols, rows, square_mm)]
    _draw_polys(img, polys, [25.0] * len(polys), ss)
    img = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
    img = cv2.GaussianBlur(img, (0, 0), blur_px)
    if camera.k1 != 0:
        img = _distort(img, camera.k1)
    img = img + noise * rng.standard_normal(img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def side_pose(vertices: np.ndarray, crease_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigid motion putting a folded sheet in front of :class:`SideCamera`.

    The crease's SVD plane becomes Z = 0 (the focal plane) and the in-plane direction
    from the free edges to the crease becomes +Y (up), as when the sheet lies on its
    free edges and is photographed from the side.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
    crease_points : (k, 3) float ndarray, mm

    Returns
    -------
    Rm : (3, 3) float ndarray
    t : (3,) float ndarray
        New coordinates are ``X @ Rm.T + t``.
    """
    from accordion.plane import fit_plane

    pl = fit_plane(crease_points)
    z = pl.normal
    down = np.asarray(vertices, float).mean(axis=0) - pl.centroid
    down -= (down @ z) * z
    if np.linalg.norm(down) < 1e-12:
        down = -pl.basis[1]
    y = -down / np.linalg.norm(down)
    x = np.cross(y, z)
    Rm = np.vstack([x, y, z])
    return Rm, -Rm @ pl.centroid
