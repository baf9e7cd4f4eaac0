"""numba kernel of :mod:`scan.apss`: per-vertex sphere fit, projection, exact MLS derivatives.

Points arrive sorted by grid cell (cell size >= (1 + GATHER_MARGIN) x the largest support).  Each
query gathers its candidate neighbours once into a local buffer (coordinates relative
to the vertex, for round-off) and reuses them over the projection iterations; it
regathers only when the projection moved further than GATHER_MARGIN supports.

The second derivatives of f(x) = u_c(x) + u_l(x).x + u_q(x)|x|^2 are propagated in
forward mode: every quantity is a tuple (value, gradient[3], Hessian[6: xx xy xz yy yz zz]).
"""

from __future__ import annotations

import math
import os

import numba as nb
import numpy as np

if "NUMBA_THREADING_LAYER" not in os.environ:
    # TBB here is too old and numba warns about it at the first parallel call; the OpenMP
    # or workqueue layers are enough for one flat prange.
    nb.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

GATHER_MARGIN = 0.1  # regather when the projection moved further than this x support


# ---- second-order forward-mode arithmetic on 10-tuples --------------------------------
@nb.njit(inline="always", cache=True)
def _dadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4],
            a[5] + b[5], a[6] + b[6], a[7] + b[7], a[8] + b[8], a[9] + b[9])


@nb.njit(inline="always", cache=True)
def _dscale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s, a[3] * s, a[4] * s,
            a[5] * s, a[6] * s, a[7] * s, a[8] * s, a[9] * s)


@nb.njit(inline="always", cache=True)
def _dmul(a, b):
    av, bv = a[0], b[0]
    return (
        av * bv,
        av * b[1] + bv * a[1],
        av * b[2] + bv * a[2],
        av * b[3] + bv * a[3],
        av * b[4] + bv * a[4] + 2.0 * a[1] * b[1],
        av * b[5] + bv * a[5] + a[1] * b[2] + a[2] * b[1],
        av * b[6] + bv * a[6] + a[1] * b[3] + a[3] * b[1],
        av * b[7] + bv * a[7] + 2.0 * a[2] * b[2],
        av * b[8] + bv * a[8] + a[2] * b[3] + a[3] * b[2],
        av * b[9] + bv * a[9] + 2.0 * a[3] * b[3],
    )


@nb.njit(inline="always", cache=True)
def _dinv(b):
    v = 1.0 / b[0]
    v2 = v * v
    v3 = 2.0 * v2 * v
    return (
        v,
        -b[1] * v2, -b[2] * v2, -b[3] * v2,
        -b[4] * v2 + v3 * b[1] * b[1],
        -b[5] * v2 + v3 * b[1] * b[2],
        -b[6] * v2 + v3 * b[1] * b[3],
        -b[7] * v2 + v3 * b[2] * b[2],
        -b[8] * v2 + v3 * b[2] * b[3],
        -b[9] * v2 + v3 * b[3] * b[3],
    )


@nb.njit(inline="always", cache=True)
def _dconst(c):
    return (c, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ---- the sphere fit ----------------------------------------------------------------------
@nb.njit(inline="always", cache=True)
def _fit_sphere(y0, y1, y2, cp, cn, ch2, m, beta):
    """Weighted algebraic sphere at y (local coords). Returns (ok, uc, ul0, ul1, ul2, uq, nnb,
    mean p (3))."""
    s0 = 0.0
    sp0 = sp1 = sp2 = 0.0
    sn0 = sn1 = sn2 = 0.0
    spn = 0.0
    spp = 0.0
    nnb = 0
    for j in range(m):
        d0 = y0 - cp[j, 0]
        d1 = y1 - cp[j, 1]
        d2 = y2 - cp[j, 2]
        dd = d0 * d0 + d1 * d1 + d2 * d2
        h2 = ch2[j]
        if dd < h2:
            t = 1.0 - dd / h2
            t2 = t * t
            w = t2 * t2
            px, py, pz = cp[j, 0], cp[j, 1], cp[j, 2]
            nx, ny, nz = cn[j, 0], cn[j, 1], cn[j, 2]
            s0 += w
            sp0 += w * px
            sp1 += w * py
            sp2 += w * pz
            sn0 += w * nx
            sn1 += w * ny
            sn2 += w * nz
            spn += w * (px * nx + py * ny + pz * nz)
            spp += w * (px * px + py * py + pz * pz)
            nnb += 1
    if s0 <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, nnb, 0.0, 0.0, 0.0
    i0 = 1.0 / s0
    mp0, mp1, mp2 = sp0 * i0, sp1 * i0, sp2 * i0
    mn0, mn1, mn2 = sn0 * i0, sn1 * i0, sn2 * i0
    num = spn - (sp0 * mn0 + sp1 * mn1 + sp2 * mn2)
    den = spp - (sp0 * mp0 + sp1 * mp1 + sp2 * mp2)
    if den <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, nnb, mp0, mp1, mp2
    uq = 0.5 * beta * num / den
    ul0 = mn0 - 2.0 * uq * mp0
    ul1 = mn1 - 2.0 * uq * mp1
    ul2 = mn2 - 2.0 * uq * mp2
    uc = -(ul0 * mp0 + ul1 * mp1 + ul2 * mp2 + uq * spp * i0)
    return True, uc, ul0, ul1, ul2, uq, nnb, mp0, mp1, mp2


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


@nb.njit(cache=True)
def _curvature_at(y0, y1, y2, cp, cn, ch2, m, beta):
    """Exact gradient and Hessian of the MLS function at y -> (ok, H, K, k1, k2, n, number of
    neighbours, weighted centroid)."""
    # accumulators: value, gradient, Hessian of the 9 weighted moments
    V = np.zeros(9)
    G = np.zeros((9, 3))
    A = np.zeros(9)        # sum of -8 t^3 / h^2 * channel (isotropic part of the Hessian)
    B = np.zeros((9, 6))   # sum of 48 t^2 / h^4 * channel * d d^T
    ch = np.empty(9)
    nnb = 0
    for j in range(m):
        d0 = y0 - cp[j, 0]
        d1 = y1 - cp[j, 1]
        d2 = y2 - cp[j, 2]
        dd = d0 * d0 + d1 * d1 + d2 * d2
        h2 = ch2[j]
        if dd < h2:
            nnb += 1
            ih2 = 1.0 / h2
            t = 1.0 - dd * ih2
            t2 = t * t
            w = t2 * t2
            a = -8.0 * t2 * t * ih2
            b = 48.0 * t2 * ih2 * ih2
            px, py, pz = cp[j, 0], cp[j, 1], cp[j, 2]
            nx, ny, nz = cn[j, 0], cn[j, 1], cn[j, 2]
            ch[0] = 1.0
            ch[1] = px
            ch[2] = py
            ch[3] = pz
            ch[4] = nx
            ch[5] = ny
            ch[6] = nz
            ch[7] = px * nx + py * ny + pz * nz
            ch[8] = px * px + py * py + pz * pz
            b00, b01, b02 = b * d0 * d0, b * d0 * d1, b * d0 * d2
            b11, b12, b22 = b * d1 * d1, b * d1 * d2, b * d2 * d2
            a0, a1, a2 = a * d0, a * d1, a * d2
            for c in range(9):
                v = ch[c]
                V[c] += w * v
                G[c, 0] += a0 * v
                G[c, 1] += a1 * v
                G[c, 2] += a2 * v
                A[c] += a * v
                B[c, 0] += b00 * v
                B[c, 1] += b01 * v
                B[c, 2] += b02 * v
                B[c, 3] += b11 * v
                B[c, 4] += b12 * v
                B[c, 5] += b22 * v
    bad = (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nnb, 0.0, 0.0, 0.0)
    if V[0] <= 0.0:
        return bad
    mc0, mc1, mc2 = V[1] / V[0], V[2] / V[0], V[3] / V[0]
    D = []
    for c in range(9):
        D.append((V[c], G[c, 0], G[c, 1], G[c, 2],
                  A[c] + B[c, 0], B[c, 1], B[c, 2], A[c] + B[c, 3], B[c, 4], A[c] + B[c, 5]))
    S0, Sp0, Sp1, Sp2, Sn0, Sn1, Sn2, Spn, Spp = D[0], D[1], D[2], D[3], D[4], D[5], D[6], D[7], D[8]
    i0 = _dinv(S0)
    mp0, mp1, mp2 = _dmul(Sp0, i0), _dmul(Sp1, i0), _dmul(Sp2, i0)
    mn0, mn1, mn2 = _dmul(Sn0, i0), _dmul(Sn1, i0), _dmul(Sn2, i0)
    num = _dadd(Spn, _dscale(_dadd(_dadd(_dmul(Sp0, mn0), _dmul(Sp1, mn1)), _dmul(Sp2, mn2)), -1.0))
    den = _dadd(Spp, _dscale(_dadd(_dadd(_dmul(Sp0, mp0), _dmul(Sp1, mp1)), _dmul(Sp2, mp2)), -1.0))
    if den[0] <= 0.0:
        return bad
    uq = _dscale(_dmul(num, _dinv(den)), 0.5 * beta)
    m2uq = _dscale(uq, -2.0)
    ul0 = _dadd(mn0, _dmul(m2uq, mp0))
    ul1 = _dadd(mn1, _dmul(m2uq, mp1))
    ul2 = _dadd(mn2, _dmul(m2uq, mp2))
    uc = _dscale(_dadd(_dadd(_dadd(_dmul(ul0, mp0), _dmul(ul1, mp1)), _dmul(ul2, mp2)),
                       _dmul(uq, _dmul(Spp, i0))), -1.0)
    X0 = (y0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    X1 = (y1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    X2 = (y2, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    XX = (y0 * y0 + y1 * y1 + y2 * y2, 2.0 * y0, 2.0 * y1, 2.0 * y2, 2.0, 0.0, 0.0, 2.0, 0.0, 2.0)
    f = _dadd(_dadd(_dadd(uc, _dmul(ul0, X0)), _dadd(_dmul(ul1, X1), _dmul(ul2, X2))), _dmul(uq, XX))
    g0, g1, g2 = f[1], f[2], f[3]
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
    h00, h01, h02, h11, h12, h22 = f[4], f[5], f[6], f[7], f[8], f[9]
    # Hf t
    ha0 = h00 * a0 + h01 * a1 + h02 * a2
    ha1 = h01 * a0 + h11 * a1 + h12 * a2
    ha2 = h02 * a0 + h12 * a1 + h22 * a2
    hb0 = h00 * b0 + h01 * b1 + h02 * b2
    hb1 = h01 * b0 + h11 * b1 + h12 * b2
    hb2 = h02 * b0 + h12 * b1 + h22 * b2
    m00 = (a0 * ha0 + a1 * ha1 + a2 * ha2) / lg
    m01 = (a0 * hb0 + a1 * hb1 + a2 * hb2) / lg
    m11 = (b0 * hb0 + b1 * hb1 + b2 * hb2) / lg
    H = 0.5 * (m00 + m11)
    K = m00 * m11 - m01 * m01
    disc = math.sqrt(0.25 * (m00 - m11) ** 2 + m01 * m01)
    return True, H, K, H + disc, H - disc, n0, n1, n2, nnb, mc0, mc1, mc2


@nb.njit(cache=True)
def _gather(gx, gy, gz, x0, Ps, Ns, Hs, starts, dims, lo, cell, margin, cp, cn, ch2):
    """Copy candidates of the gather centre g (global) into the buffers, relative to x0."""
    ci = min(max(int((gx - lo[0]) / cell), 0), dims[0] - 1)
    cj = min(max(int((gy - lo[1]) / cell), 0), dims[1] - 1)
    ck = min(max(int((gz - lo[2]) / cell), 0), dims[2] - 1)
    m = 0
    for i in range(max(ci - 1, 0), min(ci + 2, dims[0])):
        for j in range(max(cj - 1, 0), min(cj + 2, dims[1])):
            base = (i * dims[1] + j) * dims[2]
            k0 = base + max(ck - 1, 0)
            k1 = base + min(ck + 1, dims[2] - 1)
            for p in range(starts[k0], starts[k1 + 1]):
                dx = Ps[p, 0] - gx
                dy = Ps[p, 1] - gy
                dz = Ps[p, 2] - gz
                r = Hs[p] + margin
                if dx * dx + dy * dy + dz * dz < r * r:
                    cp[m, 0] = Ps[p, 0] - x0[0]
                    cp[m, 1] = Ps[p, 1] - x0[1]
                    cp[m, 2] = Ps[p, 2] - x0[2]
                    cn[m, 0] = Ns[p, 0]
                    cn[m, 1] = Ns[p, 1]
                    cn[m, 2] = Ns[p, 2]
                    ch2[m] = Hs[p] * Hs[p]
                    m += 1
    return m


@nb.njit(parallel=True, cache=True)
def apss_all(Ps, Ns, Hs, Rs, starts, dims, lo, cell, q, max_cell, tol, max_iter, beta, min_nb):
    """APSS at the query points q (indices into the cell-sorted arrays)."""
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
    cap = 27 * max_cell
    hmax = 0.0
    for i in range(len(Hs)):
        hmax = max(hmax, Hs[i])
    for c in nb.prange(nchunk):
        cp = np.empty((cap, 3))
        cn = np.empty((cap, 3))
        ch2 = np.empty(cap)
        x0 = np.empty(3)
        for qi in range(c * nq // nchunk, (c + 1) * nq // nchunk):
            v = q[qi]
            x0[0], x0[1], x0[2] = Ps[v, 0], Ps[v, 1], Ps[v, 2]
            hv = Hs[v]
            margin = GATHER_MARGIN * hv
            m = _gather(x0[0], x0[1], x0[2], x0, Ps, Ns, Hs, starts, dims, lo, cell, margin, cp, cn, ch2)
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
                    m = _gather(x0[0] + y0, x0[1] + y1, x0[2] + y2, x0, Ps, Ns, Hs, starts, dims, lo,
                                cell, margin, cp, cn, ch2)
                ok, uc, ul0, ul1, ul2, uq, nnb, _, _, _ = _fit_sphere(y0, y1, y2, cp, cn, ch2, m, beta)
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
                m = _gather(x0[0] + y0, x0[1] + y1, x0[2] + y2, x0, Ps, Ns, Hs, starts, dims, lo,
                            cell, margin, cp, cn, ch2)
            ok, H, K, k1, k2, n0, n1, n2, nnb, mp0, mp1, mp2 = _curvature_at(y0, y1, y2, cp, cn, ch2, m, beta)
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
