"""numba kernel of :mod:`scan.apss`: per-vertex sphere fit, projection, exact MLS derivatives.

Points arrive sorted by grid cell (cell size >= (1 + GATHER_MARGIN) x the largest support
/ reach).  Each query gathers its candidate neighbours once into a local buffer
(coordinates relative to the vertex, for round-off) and reuses them over the projection
iterations; it regathers only when the projection moved further than GATHER_MARGIN
supports.

The curvature is the Weingarten map of f(x) = u_c(x) + u_l(x).x + u_q(x)|x|^2, whose
coefficients depend on x through the weights.  Two forward-mode passes: first order
(value, gradient[3]) from w and grad w gives grad f, hence the normal and a tangent frame
(e, f); then second order along e and f only (value, d_e, d_f, d_ee, d_ef, d_ff), which is
all the Weingarten map needs (4 kernel rows x 9 moment channels per pass instead of the
11 x 9 of the full 3-D Hessian).  Checked against central differences of f
(tests/scan/test_apss.py).

Speed (2026-12-12, noisy torus at filter scale 10, this 2-core AVX-512 machine): the loops
over candidates are unit-stride reductions over a structure-of-arrays buffer with fastmath,
which LLVM vectorises; 1/h^2 is stored per candidate so that no division blocks it; the
gather skips cells beyond their largest support.  Kernel seconds at 100k / 1M vertices
1.45 / 18.6 before, 0.57 / 7.4 after, results equal to 1e-10 relative.  Then (same day,
the whole apss_curvature call, median of 5 / 3 runs): cells of half the gather
radius above s = 8 (reach 2; fewer points tested), gather margin 0.05 instead of 0.1 supports
(10% instead of 21% of the candidates outside their support), the tangent-frame Hessian
and a structure-of-arrays point table for the gather's tests: 0.87 -> 0.54 s (100k) and
10.1 -> 7.2 s (1M), H equal to 6e-11 of max |H|.
"""

from __future__ import annotations

import math

import numpy as np

from accordion._numba import nb

GATHER_MARGIN = 0.05  # regather when the projection moved further than this x support


# ---- the sphere fit ----------------------------------------------------------------------
# Gathered candidates live in one structure-of-arrays buffer ``cb`` (rows below, columns the
# candidates) so that the loops over candidates are unit-stride reductions that LLVM
# vectorises (fastmath allows it to reassociate the sums; measured on this machine's AVX-512:
# the curvature evaluation ~4x faster than the point-by-point loop of 9 x 11 accumulators).
_PX, _PY, _PZ, _NX, _NY, _NZ, _PN, _PP, _IH2 = range(9)
N_ROWS = 9
# kernel rows of the curvature evaluation (one pass at a time): w and grad w (3), then the
# isotropic part of the Hessian of w and its d d^T part in the tangent frame (aa, ab, bb)
N_KERNEL = 4


@nb.njit(cache=True, fastmath=True)  # not inline="always": numba-inlined, the loop is not vectorised
def _fit_sphere(y0, y1, y2, cb, m, beta):
    """Weighted algebraic sphere at y (local coords). Returns (ok, uc, ul0, ul1, ul2, uq, nnb)."""
    s0 = 0.0
    sp0 = sp1 = sp2 = 0.0
    sn0 = sn1 = sn2 = 0.0
    spn = 0.0
    spp = 0.0
    nnb = 0
    for j in range(m):
        px, py, pz = cb[_PX, j], cb[_PY, j], cb[_PZ, j]
        d0 = y0 - px
        d1 = y1 - py
        d2 = y2 - pz
        u = (d0 * d0 + d1 * d1 + d2 * d2) * cb[_IH2, j]
        t = max(1.0 - u, 0.0)
        t2 = t * t
        w = t2 * t2
        nnb += u < 1.0
        s0 += w
        sp0 += w * px
        sp1 += w * py
        sp2 += w * pz
        sn0 += w * cb[_NX, j]
        sn1 += w * cb[_NY, j]
        sn2 += w * cb[_NZ, j]
        spn += w * cb[_PN, j]
        spp += w * cb[_PP, j]
    if s0 <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, nnb
    i0 = 1.0 / s0
    mp0, mp1, mp2 = sp0 * i0, sp1 * i0, sp2 * i0
    mn0, mn1, mn2 = sn0 * i0, sn1 * i0, sn2 * i0
    num = spn - (sp0 * mn0 + sp1 * mn1 + sp2 * mn2)
    den = spp - (sp0 * mp0 + sp1 * mp1 + sp2 * mp2)
    if den <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, nnb
    uq = 0.5 * beta * num / den
    ul0 = mn0 - 2.0 * uq * mp0
    ul1 = mn1 - 2.0 * uq * mp1
    ul2 = mn2 - 2.0 * uq * mp2
    uc = -(ul0 * mp0 + ul1 * mp1 + ul2 * mp2 + uq * spp * i0)
    return True, uc, ul0, ul1, ul2, uq, nnb


@nb.njit(inline="always", cache=True)
def _project(x0, x1, x2, uc, ul0, ul1, ul2, uq, hmax):
    """Project x (local coords) on the algebraic sphere (or plane when nearly flat)."""
    lul = math.sqrt(ul0 * ul0 + ul1 * ul1 + ul2 * ul2)
    if abs(uq) * 1e6 * hmax > lul:  # sphere of radius < 1e6 supports
        c0 = -ul0 / (2.0 * uq)
        c1 = -ul1 / (2.0 * uq)
        c2 = -ul2 / (2.0 * uq)
        rho2 = c0 * c0 + c1 * c1 + c2 * c2 - uc / uq
        if rho2 < 0.0:
            return False, x0, x1, x2
        rho = math.sqrt(rho2)
        e0, e1, e2 = x0 - c0, x1 - c1, x2 - c2
        le = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        if le == 0.0:
            return False, x0, x1, x2
        s = rho / le
        return True, c0 + s * e0, c1 + s * e1, c2 + s * e2
    if lul == 0.0:
        return False, x0, x1, x2
    dist = (uc + ul0 * x0 + ul1 * x1 + ul2 * x2) / (lul * lul)
    return True, x0 - dist * ul0, x1 - dist * ul1, x2 - dist * ul2


@nb.njit(inline="always", cache=True, fastmath=True)
def _offset(y0, y1, y2, cb, j):
    """d = y - p_j, 1/h_j^2, u = |d|^2 / h_j^2 and t = max(1 - u, 0) for candidate j (a scalar
    step inlined into the loops over candidates, which LLVM still vectorises)."""
    d0 = y0 - cb[_PX, j]
    d1 = y1 - cb[_PY, j]
    d2 = y2 - cb[_PZ, j]
    ih2 = cb[_IH2, j]
    u = (d0 * d0 + d1 * d1 + d2 * d2) * ih2
    return d0, d1, d2, ih2, u, max(1.0 - u, 0.0)


@nb.njit(cache=True, fastmath=True)
def _gradient_rows(y0, y1, y2, cb, m, kb):
    """w and grad w at y for every candidate -> kb rows 0-3; returns the number of candidates
    inside their support.  w = (1 - u)^4, u = |d|^2 / h^2, d = y - p:
    grad w = a d with a = -8 (1 - u)^3 / h^2."""
    nnb = 0
    for j in range(m):
        d0, d1, d2, ih2, u, t = _offset(y0, y1, y2, cb, j)
        nnb += u < 1.0
        t2 = t * t
        a = -8.0 * t2 * t * ih2
        kb[0, j] = t2 * t2
        kb[1, j] = a * d0
        kb[2, j] = a * d1
        kb[3, j] = a * d2
    return nnb


@nb.njit(cache=True, fastmath=True)
def _tangent_hessian_rows(y0, y1, y2, e0, e1, e2, f0, f1, f2, cb, m, kb):
    """The Hessian of w, a I + b d d^T with b = 48 (1 - u)^2 / h^4, in the tangent frame (e, f):
    kb rows a, b (d.e)^2, b (d.e)(d.f), b (d.f)^2."""
    for j in range(m):
        d0, d1, d2, ih2, _, t = _offset(y0, y1, y2, cb, j)
        t2 = t * t
        b = 48.0 * t2 * ih2 * ih2
        de = d0 * e0 + d1 * e1 + d2 * e2
        df = d0 * f0 + d1 * f1 + d2 * f2
        bde = b * de
        kb[0, j] = -8.0 * t2 * t * ih2
        kb[1, j] = bde * de
        kb[2, j] = bde * df
        kb[3, j] = b * df * df


@nb.njit(cache=True, fastmath=True)
def _moments(kb, cb, m, M):
    """M[c, k] = sum_j channel_c(j) kb[k, j] for the 4 kernel rows and the 9 channels
    (1, p, n, p.n, |p|^2), three channels per pass over the candidates (12 accumulators stay
    in registers; 4 + 3 loads per 12 multiply-adds)."""
    for g in range(3):  # channels (1, px, py), (pz, nx, ny), (nz, p.n, |p|^2)
        a0 = a1 = a2 = a3 = b0 = b1 = b2 = b3 = c0 = c1 = c2 = c3 = 0.0
        r = max(3 * g - 1, 0)
        ones = g == 0  # loop-invariant: LLVM unswitches the loop on it
        for j in range(m):
            k0, k1, k2, k3 = kb[0, j], kb[1, j], kb[2, j], kb[3, j]
            u = 1.0 if ones else cb[r, j]
            v, w = cb[r + 1 - ones, j], cb[r + 2 - ones, j]
            a0 += k0 * u
            a1 += k1 * u
            a2 += k2 * u
            a3 += k3 * u
            b0 += k0 * v
            b1 += k1 * v
            b2 += k2 * v
            b3 += k3 * v
            c0 += k0 * w
            c1 += k1 * w
            c2 += k2 * w
            c3 += k3 * w
        c = 3 * g
        M[c, 0], M[c, 1], M[c, 2], M[c, 3] = a0, a1, a2, a3
        M[c + 1, 0], M[c + 1, 1], M[c + 1, 2], M[c + 1, 3] = b0, b1, b2, b3
        M[c + 2, 0], M[c + 2, 1], M[c + 2, 2], M[c + 2, 3] = c0, c1, c2, c3


# ---- first-order forward mode on 4-tuples (value, gradient[3]) -------------------------
@nb.njit(inline="always", cache=True)
def _gadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3])


@nb.njit(inline="always", cache=True)
def _gscale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s, a[3] * s)


@nb.njit(inline="always", cache=True)
def _gmul(a, b):
    return (a[0] * b[0], a[0] * b[1] + b[0] * a[1], a[0] * b[2] + b[0] * a[2], a[0] * b[3] + b[0] * a[3])


@nb.njit(inline="always", cache=True)
def _ginv(b):
    v = 1.0 / b[0]
    v2 = -v * v
    return (v, b[1] * v2, b[2] * v2, b[3] * v2)


# ---- second order along two directions on 6-tuples (value, d_e, d_f, d_ee, d_ef, d_ff) --
@nb.njit(inline="always", cache=True)
def _tadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5])


@nb.njit(inline="always", cache=True)
def _tscale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s, a[3] * s, a[4] * s, a[5] * s)


@nb.njit(inline="always", cache=True)
def _tmul(a, b):
    av, bv = a[0], b[0]
    return (
        av * bv,
        av * b[1] + bv * a[1],
        av * b[2] + bv * a[2],
        av * b[3] + bv * a[3] + 2.0 * a[1] * b[1],
        av * b[4] + bv * a[4] + a[1] * b[2] + a[2] * b[1],
        av * b[5] + bv * a[5] + 2.0 * a[2] * b[2],
    )


@nb.njit(inline="always", cache=True)
def _tinv(b):
    v = 1.0 / b[0]
    v2 = v * v
    v3 = 2.0 * v2 * v
    return (
        v,
        -b[1] * v2, -b[2] * v2,
        -b[3] * v2 + v3 * b[1] * b[1],
        -b[4] * v2 + v3 * b[1] * b[2],
        -b[5] * v2 + v3 * b[2] * b[2],
    )


@nb.njit(inline="always", cache=True)
def _mls_function(S0, Sp0, Sp1, Sp2, Sn0, Sn1, Sn2, Spn, Spp, X0, X1, X2, XX, beta, add, mul, inv, scale):
    """f = u_c + u_l.x + u_q |x|^2 of the sphere fitted to the weighted moments, in whatever
    forward-mode algebra (add, mul, inv, scale) the moments are given; -> (ok, f)."""
    i0 = inv(S0)
    mp0, mp1, mp2 = mul(Sp0, i0), mul(Sp1, i0), mul(Sp2, i0)
    mn0, mn1, mn2 = mul(Sn0, i0), mul(Sn1, i0), mul(Sn2, i0)
    num = add(Spn, scale(add(add(mul(Sp0, mn0), mul(Sp1, mn1)), mul(Sp2, mn2)), -1.0))
    den = add(Spp, scale(add(add(mul(Sp0, mp0), mul(Sp1, mp1)), mul(Sp2, mp2)), -1.0))
    if den[0] <= 0.0:
        return False, X0
    uq = scale(mul(num, inv(den)), 0.5 * beta)
    m2uq = scale(uq, -2.0)
    ul0 = add(mn0, mul(m2uq, mp0))
    ul1 = add(mn1, mul(m2uq, mp1))
    ul2 = add(mn2, mul(m2uq, mp2))
    uc = scale(add(add(add(mul(ul0, mp0), mul(ul1, mp1)), mul(ul2, mp2)), mul(uq, mul(Spp, i0))), -1.0)
    return True, add(add(add(uc, mul(ul0, X0)), add(mul(ul1, X1), mul(ul2, X2))), mul(uq, XX))


@nb.njit(cache=True)
def _curvature_at(y0, y1, y2, cb, m, beta, kb, M):
    """Exact gradient and Hessian of the MLS function at y -> (ok, H, K, k1, k2, n, number of
    neighbours, weighted centroid).

    Two passes over the candidates: w and grad w give f and grad f, hence the normal n and a
    tangent frame (e, f); then only the tangent block of the Hessian is needed, e^T Hf e,
    e^T Hf f, f^T Hf f, propagated in second-order forward mode along e and f (4 kernel rows
    x 9 channels per pass instead of the 11 x 9 of the full Hessian).
    """
    nnb = _gradient_rows(y0, y1, y2, cb, m, kb)
    _moments(kb, cb, m, M)
    bad = (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nnb, 0.0, 0.0, 0.0)
    if M[0, 0] <= 0.0:
        return bad
    mc0, mc1, mc2 = M[1, 0] / M[0, 0], M[2, 0] / M[0, 0], M[3, 0] / M[0, 0]
    G = [(M[c, 0], M[c, 1], M[c, 2], M[c, 3]) for c in range(9)]
    X0 = (y0, 1.0, 0.0, 0.0)
    X1 = (y1, 0.0, 1.0, 0.0)
    X2 = (y2, 0.0, 0.0, 1.0)
    XX = (y0 * y0 + y1 * y1 + y2 * y2, 2.0 * y0, 2.0 * y1, 2.0 * y2)
    ok, g = _mls_function(G[0], G[1], G[2], G[3], G[4], G[5], G[6], G[7], G[8], X0, X1, X2, XX, beta,
                          _gadd, _gmul, _ginv, _gscale)
    if not ok:
        return bad
    g0, g1, g2 = g[1], g[2], g[3]
    lg = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
    if not lg > 0.0:
        return bad
    n0, n1, n2 = g0 / lg, g1 / lg, g2 / lg
    # tangent basis
    if abs(n0) < 0.9:
        a0, a1, a2 = 0.0, -n2, n1  # n x e_x
    else:
        a0, a1, a2 = n2, 0.0, -n0  # n x e_y (up to sign)
    la = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    a0, a1, a2 = a0 / la, a1 / la, a2 / la
    b0 = n1 * a2 - n2 * a1
    b1 = n2 * a0 - n0 * a2
    b2 = n0 * a1 - n1 * a0
    # first derivatives along a, b of each moment, from the gradient pass
    D = []
    for c in range(9):
        D.append((M[c, 1] * a0 + M[c, 2] * a1 + M[c, 3] * a2, M[c, 1] * b0 + M[c, 2] * b1 + M[c, 3] * b2))
    _tangent_hessian_rows(y0, y1, y2, a0, a1, a2, b0, b1, b2, cb, m, kb)
    _moments(kb, cb, m, M)
    T = []
    for c in range(9):
        iso = M[c, 0]
        T.append((G[c][0], D[c][0], D[c][1], iso + M[c, 1], M[c, 2], iso + M[c, 3]))
    ya = y0 * a0 + y1 * a1 + y2 * a2
    yb = y0 * b0 + y1 * b1 + y2 * b2
    Y0 = (y0, a0, b0, 0.0, 0.0, 0.0)
    Y1 = (y1, a1, b1, 0.0, 0.0, 0.0)
    Y2 = (y2, a2, b2, 0.0, 0.0, 0.0)
    YY = (XX[0], 2.0 * ya, 2.0 * yb, 2.0, 0.0, 2.0)  # |a| = |b| = 1, a.b = 0
    ok, f = _mls_function(T[0], T[1], T[2], T[3], T[4], T[5], T[6], T[7], T[8], Y0, Y1, Y2, YY, beta,
                          _tadd, _tmul, _tinv, _tscale)
    if not ok:
        return bad
    m00 = f[3] / lg
    m01 = f[4] / lg
    m11 = f[5] / lg
    H = 0.5 * (m00 + m11)
    K = m00 * m11 - m01 * m01
    disc = math.sqrt(0.25 * (m00 - m11) ** 2 + m01 * m01)
    return True, H, K, H + disc, H - disc, n0, n1, n2, nnb, mc0, mc1, mc2


# rows of the cell-sorted point table ``PT`` (structure of arrays: unit-stride tests)
_TX, _TY, _TZ, _TNX, _TNY, _TNZ, _TH, _TIH2 = range(8)


def point_table(P, N, h, order):
    """The point table of :func:`apss_all`: points ``P`` (n, 3), unit normals ``N`` (n, 3) and
    supports ``h`` (n,) in the cell order ``order``, one row per quantity -> (8, n)."""
    PT = np.empty((8, len(order)))
    PT[_TX:_TZ + 1] = P[order].T
    PT[_TNX:_TNZ + 1] = N[order].T
    PT[_TH] = h[order]
    PT[_TIH2] = 1.0 / (PT[_TH] * PT[_TH])
    return PT


@nb.njit(cache=True, fastmath=True)
def _test_range(PT, s, e, gx, gy, gz, margin, fb):
    """fb[t] = whether point s + t lies within its support + margin of g (vectorised)."""
    for p in range(s, e):
        dx = PT[_TX, p] - gx
        dy = PT[_TY, p] - gy
        dz = PT[_TZ, p] - gz
        r = PT[_TH, p] + margin
        fb[p - s] = dx * dx + dy * dy + dz * dz < r * r


@nb.njit(cache=True)
def _gather(gx, gy, gz, x0, PT, starts, dims, lo, cell, reach, hcell, margin, cb, ib, fb):
    """Copy the candidates of gather centre g (global coords) into ``cb``, relative to x0.

    A point p is a candidate when |p - g| < h_p + margin.  Of the (2 reach + 1)^3 cells
    around g's, a cell is visited only if its box is nearer to g than its largest support
    (``hcell``) plus the margin: with noisy radii the largest support, which sets the cell
    size, is 1.3-1.6 x the median (torus, 100k-1M vertices).  A cell's points are tested in
    one vectorised pass (``_test_range``), then compacted without branches (every tested
    index written, the count advanced past candidates); the candidates' rows are copied
    afterwards.
    """
    fi = (gx - lo[0]) / cell
    fj = (gy - lo[1]) / cell
    fk = (gz - lo[2]) / cell
    ci = min(max(int(fi), 0), dims[0] - 1)
    cj = min(max(int(fj), 0), dims[1] - 1)
    ck = min(max(int(fk), 0), dims[2] - 1)
    m = 0
    for i in range(max(ci - reach, 0), min(ci + reach + 1, dims[0])):
        ex = max(i - fi, fi - (i + 1), 0.0) * cell
        for j in range(max(cj - reach, 0), min(cj + reach + 1, dims[1])):
            ey = max(j - fj, fj - (j + 1), 0.0) * cell
            exy = ex * ex + ey * ey
            base = (i * dims[1] + j) * dims[2]
            for k in range(max(ck - reach, 0), min(ck + reach + 1, dims[2])):
                c = base + k
                ez = max(k - fk, fk - (k + 1), 0.0) * cell
                r = hcell[c] + margin
                if exy + ez * ez >= r * r:  # also skips empty cells (hcell 0)
                    continue
                s, e = starts[c], starts[c + 1]
                _test_range(PT, s, e, gx, gy, gz, margin, fb)
                for t in range(e - s):
                    ib[m] = s + t
                    m += fb[t]
    for a in range(m):
        p = ib[a]
        px = PT[_TX, p] - x0[0]
        py = PT[_TY, p] - x0[1]
        pz = PT[_TZ, p] - x0[2]
        nx, ny, nz = PT[_TNX, p], PT[_TNY, p], PT[_TNZ, p]
        cb[_PX, a], cb[_PY, a], cb[_PZ, a] = px, py, pz
        cb[_NX, a], cb[_NY, a], cb[_NZ, a] = nx, ny, nz
        cb[_PN, a] = px * nx + py * ny + pz * nz
        cb[_PP, a] = px * px + py * py + pz * pz
        cb[_IH2, a] = PT[_TIH2, p]
    return m


@nb.njit(parallel=True, cache=True)
def apss_all(PT, Rs, starts, dims, lo, cell, reach, hcell, q, cap, tol, max_iter, beta, min_nb):
    """APSS at the query points q (indices into the cell-sorted point table ``PT``: rows x, y,
    z, normal (3), support h, 1/h^2, as :func:`point_table` builds it)."""
    nq = len(q)
    outH = np.full(nq, np.nan)
    outK = np.full(nq, np.nan)
    outk1 = np.full(nq, np.nan)
    outk2 = np.full(nq, np.nan)
    outn = np.full((nq, 3), np.nan)
    outy = np.full((nq, 3), np.nan)
    outnb = np.zeros(nq, dtype=np.int64)
    outoff = np.full(nq, np.nan)
    outit = np.zeros(nq, dtype=np.int64)
    nchunk = max(1, min(nq, 256))
    hmax = PT[_TH].max()
    cellmax = 0
    for c in range(len(starts) - 1):
        cellmax = max(cellmax, starts[c + 1] - starts[c])
    for c in nb.prange(nchunk):
        cb = np.empty((N_ROWS, cap))
        kb = np.empty((N_KERNEL, cap))
        ib = np.empty(cap, dtype=np.int64)
        fb = np.empty(cellmax, dtype=np.bool_)
        M = np.empty((9, N_KERNEL))
        x0 = np.empty(3)
        for qi in range(c * nq // nchunk, (c + 1) * nq // nchunk):
            v = q[qi]
            x0[0], x0[1], x0[2] = PT[_TX, v], PT[_TY, v], PT[_TZ, v]
            hv = PT[_TH, v]
            margin = GATHER_MARGIN * hv
            m = _gather(x0[0], x0[1], x0[2], x0, PT, starts, dims, lo, cell, reach, hcell, margin, cb, ib, fb)
            g0 = g1 = g2 = 0.0  # gather centre, local coords
            y0 = y1 = y2 = 0.0
            ok = True
            it = 0
            stop = tol * Rs[v]
            for _ in range(max_iter):
                it += 1
                dg = (y0 - g0) ** 2 + (y1 - g1) ** 2 + (y2 - g2) ** 2
                if dg > margin * margin:
                    g0, g1, g2 = y0, y1, y2
                    m = _gather(x0[0] + y0, x0[1] + y1, x0[2] + y2, x0, PT, starts, dims,
                                lo, cell, reach, hcell, margin, cb, ib, fb)
                ok, uc, ul0, ul1, ul2, uq, nnb = _fit_sphere(y0, y1, y2, cb, m, beta)
                if not ok or nnb < min_nb:
                    ok = False
                    break
                ok, z0, z1, z2 = _project(0.0, 0.0, 0.0, uc, ul0, ul1, ul2, uq, hmax)
                if not ok:
                    break
                step = math.sqrt((z0 - y0) ** 2 + (z1 - y1) ** 2 + (z2 - y2) ** 2)
                y0, y1, y2 = z0, z1, z2
                if step <= stop:
                    break
            outit[qi] = it
            if not ok:
                continue
            dg = (y0 - g0) ** 2 + (y1 - g1) ** 2 + (y2 - g2) ** 2
            if dg > margin * margin:
                m = _gather(x0[0] + y0, x0[1] + y1, x0[2] + y2, x0, PT, starts, dims,
                            lo, cell, reach, hcell, margin, cb, ib, fb)
            ok, H, K, k1, k2, n0, n1, n2, nnb, mp0, mp1, mp2 = _curvature_at(y0, y1, y2, cb, m, beta, kb, M)
            outnb[qi] = nnb
            if not ok or nnb < min_nb:
                continue
            outH[qi], outK[qi], outk1[qi], outk2[qi] = H, K, k1, k2
            outn[qi, 0], outn[qi, 1], outn[qi, 2] = n0, n1, n2
            outy[qi, 0], outy[qi, 1], outy[qi, 2] = x0[0] + y0, x0[1] + y1, x0[2] + y2
            e0, e1, e2 = mp0 - y0, mp1 - y1, mp2 - y2
            en = e0 * n0 + e1 * n1 + e2 * n2
            e0, e1, e2 = e0 - en * n0, e1 - en * n1, e2 - en * n2
            outoff[qi] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) / hv
    return outH, outK, outk1, outk2, outn, outy, outnb, outoff, outit


# ---- k nearest neighbours on a grid ------------------------------------------------------
@nb.njit(parallel=True, cache=True)
def knn(Qs, Ps, starts, dims, lo, cell, k, last_only):
    """The k nearest of the (cell-sorted) points Ps to each query point Qs.

    Exact: the search grows by one ring of cells until the k-th smallest distance found is
    no larger than the distance from the query to the searched block's boundary (any point
    outside the block is further).  Returns (distances (nq, k), indices into Ps (nq, k)),
    ascending; with ``last_only`` just the k-th distance, (nq, 1), and no indices (nq, 0).
    """
    n = len(Qs)
    dist = np.empty((n, 1 if last_only else k))
    index = np.empty((n, 0 if last_only else k), dtype=np.int64)
    nchunk = max(1, min(n, 256))
    for c in nb.prange(nchunk):
        best = np.empty(k)
        bi = np.empty(k, dtype=np.int64)
        for i in range(c * n // nchunk, (c + 1) * n // nchunk):
            x0, x1, x2 = Qs[i, 0], Qs[i, 1], Qs[i, 2]
            ci = min(max(int((x0 - lo[0]) / cell), 0), dims[0] - 1)
            cj = min(max(int((x1 - lo[1]) / cell), 0), dims[1] - 1)
            ck = min(max(int((x2 - lo[2]) / cell), 0), dims[2] - 1)
            ring = 1
            while True:
                best[:] = np.inf
                bi[:] = -1
                i0, i1 = max(ci - ring, 0), min(ci + ring + 1, dims[0])
                j0, j1 = max(cj - ring, 0), min(cj + ring + 1, dims[1])
                k0, k1 = max(ck - ring, 0), min(ck + ring + 1, dims[2])
                for a in range(i0, i1):
                    for b in range(j0, j1):
                        base = (a * dims[1] + b) * dims[2]
                        for p in range(starts[base + k0], starts[base + k1]):
                            d0 = Ps[p, 0] - x0
                            d1 = Ps[p, 1] - x1
                            d2 = Ps[p, 2] - x2
                            dd = d0 * d0 + d1 * d1 + d2 * d2
                            if dd < best[k - 1]:
                                s = k - 1
                                while s > 0 and best[s - 1] > dd:
                                    best[s] = best[s - 1]
                                    bi[s] = bi[s - 1]
                                    s -= 1
                                best[s] = dd
                                bi[s] = p
                # distance to the block's boundary (a face at the grid's edge bounds nothing)
                edge = np.inf
                if i0 > 0:
                    edge = min(edge, x0 - (lo[0] + i0 * cell))
                if i1 < dims[0]:
                    edge = min(edge, lo[0] + i1 * cell - x0)
                if j0 > 0:
                    edge = min(edge, x1 - (lo[1] + j0 * cell))
                if j1 < dims[1]:
                    edge = min(edge, lo[1] + j1 * cell - x1)
                if k0 > 0:
                    edge = min(edge, x2 - (lo[2] + k0 * cell))
                if k1 < dims[2]:
                    edge = min(edge, lo[2] + k1 * cell - x2)
                if edge == np.inf or (edge > 0.0 and best[k - 1] <= edge * edge):
                    break
                ring += 1
            if last_only:
                dist[i, 0] = math.sqrt(best[k - 1])
            else:
                for s in range(k):
                    dist[i, s] = math.sqrt(best[s])
                    index[i, s] = bi[s]
    return dist, index


@nb.njit(cache=True)
def counting_order(key, starts):
    """Stable counting sort: the permutation that sorts ``key`` given the cell starts
    (``starts[c]``: number of keys below c)."""
    nxt = starts[:-1].copy()
    order = np.empty(len(key), dtype=np.int64)
    for i in range(len(key)):
        c = key[i]
        order[nxt[c]] = i
        nxt[c] += 1
    return order
