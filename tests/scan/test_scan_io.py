"""Reading and cleaning scans; the input-order bookkeeping."""

import numpy as np
import pytest
import trimesh

from scan.io import RawScan, ScanFormatError, clean_scan, load_scan, to_input_order
from scan.surfaces import saddle


@pytest.fixture(scope="module")
def mesh():
    S = saddle(n=2500)
    return trimesh.Trimesh(S.vertices, S.faces, process=False)


@pytest.mark.parametrize("name, kw", [("m.ply", {}), ("a.ply", {"encoding": "ascii"}), ("m.obj", {}),
                                      ("m.stl", {})])
def test_formats_round_trip(tmp_path, mesh, name, kw):
    p = tmp_path / name
    mesh.export(p, **kw)
    raw = load_scan(p)
    assert raw.faces is not None
    if name.endswith(".stl"):
        assert len(raw.vertices) == 3 * len(mesh.faces)  # triangle soup, merged by cleaning
        c = clean_scan(raw)
        assert len(c.vertices) == len(mesh.vertices)
        assert c.removed["duplicate_merged"] == 3 * len(mesh.faces) - len(mesh.vertices)
    else:
        np.testing.assert_allclose(raw.vertices, mesh.vertices, atol=1e-5)  # float32 PLY


def test_point_cloud(tmp_path, mesh):
    p = tmp_path / "pc.ply"
    trimesh.PointCloud(mesh.vertices).export(p)
    raw = load_scan(p)
    assert raw.faces is None
    c = clean_scan(raw)
    assert c.faces is None and len(c.vertices) == len(mesh.vertices)
    # PCA normals, consistently oriented, along the exact ones up to one global sign
    S = saddle(n=2500)
    dots = np.einsum("ij,ij->i", c.normals, S.normals[c.input_to_clean >= 0])
    assert np.all(np.abs(dots) > 0.95)
    assert np.all(dots > 0) or np.all(dots < 0)


@pytest.mark.parametrize("content, match", [
    (b"", "empty"),
    (b"hello world\n", "mesh"),
    (b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\n"
     b"property float z\nend_header\n" + b"\x00" * 40, "read"),
])
def test_bad_files(tmp_path, content, match):
    p = tmp_path / "bad.ply"
    p.write_bytes(content)
    with pytest.raises(ScanFormatError, match=match):
        load_scan(p)


def test_nan_only_and_missing(tmp_path):
    p = tmp_path / "nan.ply"
    trimesh.PointCloud(np.full((50, 3), np.nan)).export(p)
    with pytest.raises(ScanFormatError):
        load_scan(p)
    with pytest.raises(ScanFormatError, match="no such file"):
        load_scan(tmp_path / "missing.ply")


def test_cleaning_keeps_input_order(mesh):
    V = np.array(mesh.vertices, float)
    F = np.array(mesh.faces)
    n = len(V)
    V = np.vstack([V, V[:5], [[np.nan, 0, 0]], [[1e3, 1e3, 1e3]] * 20])  # duplicates, NaN, a far piece
    far = np.arange(n + 6, n + 26)
    F = np.vstack([F, [[n, n + 1, n + 2]], [[far[0], far[1], far[2]]]])
    V[far] += np.random.default_rng(0).normal(size=(20, 3))
    rng = np.random.default_rng(1)
    spikes = rng.choice(n, 10, replace=False)
    V[spikes, 2] += 8.0  # outliers: 8 mm off a surface sampled every ~1.6 mm
    c = clean_scan(RawScan(V, F))
    m = c.input_to_clean
    assert m[n + 5] == -1  # NaN vertex
    np.testing.assert_array_equal(m[n:n + 5], m[:5])  # duplicates map to their representative
    assert np.all(m[far] == -1)  # small disconnected piece
    assert np.all(m[spikes] == -1)
    assert c.removed["outliers"] <= 10 + 5  # spikes, at most a few neighbours
    vals = np.arange(len(c.vertices), dtype=float)
    back = to_input_order(vals, m)
    assert np.isnan(back[n + 5]) and back[n] == back[0]
    np.testing.assert_allclose(c.vertices[m[m >= 0]], V[m >= 0])


def test_inconsistent_winding_is_repaired():
    from scan.io import winding_inconsistency
    from scan.surfaces import cylinder

    S = cylinder(n=4000)
    assert winding_inconsistency(S.faces, len(S.vertices)) == 0.0
    F = S.faces.copy()
    half = S.vertices[F[:, 0], 2] > 0
    F[half] = F[half][:, ::-1]  # half of the patch wound the other way
    assert winding_inconsistency(F, len(S.vertices)) > 0
    c = clean_scan(RawScan(S.vertices, F))
    assert c.removed["reoriented_normals"] > 0
    dots = np.einsum("ij,ij->i", c.normals, S.normals[c.input_to_clean >= 0])
    assert np.all(dots > 0.9) or np.all(dots < -0.9)


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def test_point_cloud_normals_point_outward_whatever_the_pose():
    """A sphere and a spherical cap as point clouds: the estimated normals point outward
    (H = +1/R by the conventions) in every pose.  Until 2026-12-13 the global sign followed
    the SVD's thinnest axis, whose sign is arbitrary: the same cap came out inward in
    three of six poses (outside check)."""
    from scan.io import estimate_normals
    from scan.surfaces import sphere

    S = sphere(R=20.0, n=4000)
    cap = S.vertices[S.vertices[:, 2] > 8.0]  # a dome, ~30% of the sphere
    rng = np.random.default_rng(3)
    for P in (S.vertices, cap):
        for _ in range(6):
            Q = _rotation(rng)
            X = P @ Q.T + rng.normal(size=3) * 50.0
            N = estimate_normals(X)
            centre = np.zeros(3) @ Q.T + (X - P @ Q.T)[0]
            outward = np.einsum("ij,ij->i", N, X - centre) / np.linalg.norm(X - centre, axis=1)
            assert np.mean(outward > 0.9) > 0.99


def test_planar_and_collinear_point_clouds():
    """An exactly planar cloud crashed open3d's normal orientation (Qhull precision error,
    exit 3 'internal error'); now it is analysed (one normal).  A collinear cloud is not a
    surface: refused (exit 2 in the CLI)."""
    from scan.io import estimate_normals

    g = np.linspace(0.0, 30.0, 61)
    X, Y = np.meshgrid(g, g)
    P = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)]) @ _rotation(np.random.default_rng(1)).T
    N = estimate_normals(P)
    assert np.allclose(np.abs(N @ N[0]), 1.0)
    assert np.all(N @ N[0] > 0)
    t = np.linspace(0.0, 50.0, 500)
    line = np.column_stack([t, 2 * t, -t])
    with pytest.raises(ScanFormatError, match="line"):
        clean_scan(RawScan(line, None, None))


@pytest.mark.parametrize("keep", [0.5, 0.9])
def test_a_truncated_ascii_ply_is_refused(tmp_path, mesh, keep):
    """trimesh reads a cut ASCII PLY without complaint; the header's counts catch it
    (outside check, 2026-12-13: half of a sphere's file was analysed)."""
    full = tmp_path / "full.ply"
    full.write_bytes(trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).export(file_type="ply",
                                                                                      encoding="ascii"))
    assert len(load_scan(full).faces) == len(mesh.faces)
    data = full.read_bytes()
    cut = tmp_path / "cut.ply"
    cut.write_bytes(data[: data.rfind(b"\n", 0, int(keep * len(data))) + 1])
    with pytest.raises(ScanFormatError, match="truncated"):
        load_scan(cut)


def test_a_directory_is_named_as_one(tmp_path):
    d = tmp_path / "scan.ply"
    d.mkdir()
    with pytest.raises(ScanFormatError, match="directory"):
        load_scan(d)


@pytest.mark.parametrize("flank_deg", [65.0, 70.0])
@pytest.mark.parametrize("spacing, noise", [(0.3, 0.0), (0.3, 0.1), (0.6, 0.1)])
def test_point_cloud_normals_keep_one_side_across_a_sharp_fold(flank_deg, spacing, noise):
    """A straight fold whose flanks fall 65 or 70 deg from the ridge (folds of 130 and 140
    deg, the outward normals 130-140 deg apart), as a point cloud: every normal more than
    2.5 spacings from the ridge on the same side of the sheet.  open3d's propagation
    (Hoppe's rule, used until 2026-12-15) flipped one flank in every case (49-51% of the
    points on the other side); measured with the chord rule: at least 99.3%."""
    from scan.io import estimate_normals

    rng = np.random.default_rng(int(flank_deg) + int(100 * spacing))
    x, u = np.meshgrid(np.arange(-20.0, 20.0, spacing), np.arange(-15.0, 15.0, spacing), indexing="ij")
    x, u = x.ravel(), u.ravel()
    f = np.radians(flank_deg)
    P = np.column_stack([x, u * np.cos(f), -np.abs(u) * np.sin(f)]) + rng.normal(0.0, noise, (len(x), 3))
    up = np.where((u > 0)[:, None], [0.0, np.sin(f), np.cos(f)], [0.0, -np.sin(f), np.cos(f)])
    Q = _rotation(rng)
    N = estimate_normals(P @ Q.T) @ Q  # posed: the rule does not lean on the axes
    far = np.abs(u) > 2.5 * spacing
    same = np.einsum("ij,ij->i", N, up)[far] > 0
    assert max(same.mean(), 1.0 - same.mean()) > 0.99


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_point_cloud_normals_of_a_hairpin(noise):
    """Two layers 1.5 mm apart (3 spacings) joined by a half cylinder: every normal on the
    sheet's one side.  With the bridges across apexes counted through Hoppe's rule (the
    first version of scan.io.orient_normals) half the sheet flipped (the review: 49-50%);
    open3d's propagation and the present rule: none."""
    from scan.io import estimate_normals

    h, r = 0.5, 0.75
    xs, ys = np.arange(0.0, 20.0, h), np.arange(0.0, 20.0, h)
    X, Y = np.meshgrid(xs, ys)
    flat = [np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, s * r)]) for s in (1, -1)]
    th = np.linspace(np.pi / 2, 3 * np.pi / 2, int(round(np.pi * r / h)) + 1)[1:-1]
    Xb, Tb = np.meshgrid(xs, th)
    bend = np.column_stack([Xb.ravel(), r * np.cos(Tb.ravel()), r * np.sin(Tb.ravel())])
    P = np.vstack(flat + [bend])
    T = np.vstack([np.tile([0.0, 0, 1], (X.size, 1)), np.tile([0.0, 0, -1], (X.size, 1)),
                   np.column_stack([np.zeros(Xb.size), np.cos(Tb.ravel()), np.sin(Tb.ravel())])])
    rng = np.random.default_rng(5)
    Q = _rotation(rng)
    N = estimate_normals((P + rng.normal(0.0, noise, P.shape)) @ Q.T) @ Q
    out = np.einsum("ij,ij->i", N, T) > 0
    assert out.all() or not out.any()


def test_point_cloud_normals_of_a_sheet_in_two_pieces():
    """A saddle cut in two by a 5 mm gap: one orientation for both pieces.  With each piece
    signed on its own (the first version of scan.io.orient_normals) the two came out on
    opposite sides (the review); the pieces are now joined by their nearest points."""
    from scan.io import estimate_normals

    x, y = np.meshgrid(np.arange(-30.0, 30.0, 0.8), np.arange(-30.0, 30.0, 0.8), indexing="ij")
    x, y = x.ravel(), y.ravel()
    keep = np.abs(x - 10.0) > 2.5
    x, y = x[keep], y[keep]
    a = 30.0
    P = np.column_stack([x, y, (x * x - y * y) / (2 * a)])
    T = np.column_stack([-x / a, y / a, np.ones_like(x)])
    Q = _rotation(np.random.default_rng(6))
    N = estimate_normals(P @ Q.T) @ Q
    out = np.einsum("ij,ij->i", N, T) > 0
    assert out.all() or not out.any()
