"""numba kernel of :mod:`sim.plate`: energy, gradient and exact Hessian of the grid plate stencils.

The stencil energy depends on the 27 node coordinates only through five vectors that are
linear in them, z = (X_u, X_v, X_uu, X_vv, X_uv) (15 numbers, ``coef`` rows 0-4), so

    grad_x = C^T grad_z,   hess_x = C^T hess_z C,   C = coef (x) I_3.

With s_q = a_q . n (a_q = X_uu, X_vv, X_uv; n = m / |m|, m = X_u x X_v) and the energy
W(s) = (B A / 2)[(s_1 + s_2)^2 - 2(1 - nu)(s_1 s_2 - s_3^2)]:

    ds_q/dX_u = X_v x y_q,  ds_q/dX_v = y_q x X_u,  ds_q/da_q = n,  y_q = (I - n n^T) a_q / |m|,
    hess_z = G^T (d^2W/ds^2) G + sum_q w_q d^2 s_q / dz^2,  w_q = dW/ds_q,

where d^2 s_q/dz^2 has three parts: J^T F_q J in (X_u, X_v) with J = dm/d(X_u, X_v) =
[-[X_v]x, [X_u]x] and F_q = d^2(a_q . m/|m|)/dm^2 = -(a_q n^T + n a_q^T + (a_q . n)(I - 3 n n^T)) / |m|^2;
the bilinear term y_q . (dX_u x dX_v); and (I - n n^T) J / |m| between a_q and (X_u, X_v).
This is the same closed form as sim.plate's dual-number path (which differentiates the
gradient numerically in 27 directions); the tests check both against finite differences.
"""

from __future__ import annotations

import numpy as np

from accordion._numba import nb


@nb.njit(cache=True, inline="always")
def _skew(v, out, r0, c0, sign):
    """out[r0:r0+3, c0:c0+3] += sign * [v]x."""
    out[r0 + 0, c0 + 1] += -sign * v[2]
    out[r0 + 0, c0 + 2] += sign * v[1]
    out[r0 + 1, c0 + 0] += sign * v[2]
    out[r0 + 1, c0 + 2] += -sign * v[0]
    out[r0 + 2, c0 + 0] += -sign * v[1]
    out[r0 + 2, c0 + 1] += sign * v[0]


@nb.njit(cache=True, inline="always")
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@nb.njit(cache=True, inline="always")
def _outputs(n, width, order):
    """Energy (n,), gradient (n, width) and Hessian (n, width, width) arrays; the ones the
    ``order`` does not ask for have zero rows."""
    return (np.empty(n), np.empty((n if order >= 1 else 0, width)),
            np.empty((n if order >= 2 else 0, width, width)))


@nb.njit(cache=True, inline="always")
def _combine(x, nodes, C, out):
    """out[p, d] = sum_j C[p, j] x[nodes[j], d]: rows of the element's coefficient matrix C
    applied to its node positions (zero coefficients skipped)."""
    for p in range(C.shape[0]):
        for j in range(C.shape[1]):
            c = C[p, j]
            if c != 0.0:
                node = nodes[j]
                for d in range(3):
                    out[p, d] += c * x[node, d]


@nb.njit(cache=True, parallel=True)
def plate_kernel(x, nodes, coef, area, rest, ysign, yoff, B, nu, order):
    """Energy (k,), gradient (k, 27) and Hessian (k, 27, 27) of every stencil.

    ``ysign``, ``yoff`` (k, 9): each stencil node enters as (x, ysign y + yoff, z), the
    mirror image about y = yoff / 2 where ysign = -1 (a half model's stencils on its mirror
    plane, ``sim.plate.mirror_stencils``; 1 and 0 elsewhere); the gradient and Hessian rows
    of its y are multiplied by ysign.

    ``rest`` (k, 3): the rest second fundamental form (II_uu, II_vv, II_uv) of each stencil,
    1/mm (zero for a flat sheet; the crease bands of ``sim.plate.band_rest_curvature``): the
    energy is W(s - rest), whose derivatives in z are those of W with s - rest in w_q.

    ``order`` 0 fills only the energy, 1 also the gradient, 2 all three (the unused arrays
    are returned with zero size).
    """
    k = nodes.shape[0]
    energy, grad, hess = _outputs(k, 27, order)
    for s in nb.prange(k):
        z = np.zeros((5, 3))
        _combine(x, nodes[s], coef[s], z)
        for j in range(9):
            if ysign[s, j] != 1.0 or yoff[s, j] != 0.0:  # mirrored: undo the plain y, add the image's
                yj = x[nodes[s, j], 1]
                for p in range(5):
                    z[p, 1] += coef[s, p, j] * ((ysign[s, j] - 1.0) * yj + yoff[s, j])
        xu = z[0]
        xv = z[1]
        m = np.empty(3)
        _cross(xu, xv, m)
        r = np.sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2])
        n = m / r
        sq = np.empty(3)
        for q in range(3):
            sq[q] = z[2 + q, 0] * n[0] + z[2 + q, 1] * n[1] + z[2 + q, 2] * n[2]
        BA = B * area[s]
        dv = np.empty(3)
        for q in range(3):
            dv[q] = sq[q] - rest[s, q]
        tr = dv[0] + dv[1]
        energy[s] = 0.5 * BA * (tr * tr - 2.0 * (1.0 - nu) * (dv[0] * dv[1] - dv[2] * dv[2]))
        if order == 0:
            continue
        w = np.empty(3)
        w[0] = BA * (tr - (1.0 - nu) * dv[1])
        w[1] = BA * (tr - (1.0 - nu) * dv[0])
        w[2] = 2.0 * (1.0 - nu) * BA * dv[2]
        # G[q] = ds_q/dz (15,)
        G = np.zeros((3, 15))
        y = np.empty(3)
        t3 = np.empty(3)
        for q in range(3):
            a = z[2 + q]
            an = sq[q]
            for d in range(3):
                y[d] = (a[d] - n[d] * an) / r
            _cross(xv, y, t3)
            G[q, 0:3] = t3
            _cross(y, xu, t3)
            G[q, 3:6] = t3
            G[q, 6 + 3 * q:9 + 3 * q] = n
        gz = np.zeros(15)
        for q in range(3):
            for i in range(15):
                gz[i] += w[q] * G[q, i]
        gx = np.zeros(27)
        for j in range(9):
            for p in range(5):
                c = coef[s, p, j]
                if c != 0.0:
                    for d in range(3):
                        gx[3 * j + d] += c * gz[3 * p + d]
            gx[3 * j + 1] *= ysign[s, j]
        grad[s] = gx
        if order == 1:
            continue
        # d^2W/ds^2
        Hs = np.zeros((3, 3))
        Hs[0, 0] = BA
        Hs[1, 1] = BA
        Hs[0, 1] = nu * BA
        Hs[1, 0] = nu * BA
        Hs[2, 2] = 2.0 * (1.0 - nu) * BA
        Hz = np.zeros((15, 15))
        for q in range(3):
            for q2 in range(3):
                h = Hs[q, q2]
                if h != 0.0:
                    for i in range(15):
                        gi = h * G[q, i]
                        for i2 in range(15):
                            Hz[i, i2] += gi * G[q2, i2]
        # A = sum w_q a_q, Y = sum w_q y_q
        A = np.zeros(3)
        for q in range(3):
            for d in range(3):
                A[d] += w[q] * z[2 + q, d]
        An = A[0] * n[0] + A[1] * n[1] + A[2] * n[2]
        Y = np.empty(3)
        for d in range(3):
            Y[d] = (A[d] - n[d] * An) / r
        # F = -(A n^T + n A^T + (A.n)(I - 3 n n^T)) / r^2
        F = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                F[i, j] = -(A[i] * n[j] + n[i] * A[j] + An * ((1.0 if i == j else 0.0) - 3.0 * n[i] * n[j])) / (r * r)
        J = np.zeros((3, 6))
        _skew(xv, J, 0, 0, -1.0)
        _skew(xu, J, 0, 3, 1.0)
        FJ = F @ J
        for i in range(6):
            for i2 in range(6):
                acc = 0.0
                for d in range(3):
                    acc += J[d, i] * FJ[d, i2]
                Hz[i, i2] += acc
        # y . (dX_u x dX_v): block (X_u, X_v) = -[Y]x, (X_v, X_u) = [Y]x
        _skew(Y, Hz, 0, 3, -1.0)
        _skew(Y, Hz, 3, 0, 1.0)
        # between a_q and (X_u, X_v): w_q (I - n n^T) J / r
        PJ = np.empty((3, 6))
        for i in range(3):
            for i2 in range(6):
                acc = 0.0
                for d in range(3):
                    acc += ((1.0 if i == d else 0.0) - n[i] * n[d]) * J[d, i2]
                PJ[i, i2] = acc / r
        for q in range(3):
            for i in range(3):
                for i2 in range(6):
                    v = w[q] * PJ[i, i2]
                    Hz[6 + 3 * q + i, i2] += v
                    Hz[i2, 6 + 3 * q + i] += v
        # hess_x = C^T Hz C
        T = np.zeros((15, 27))
        for j2 in range(9):
            for p2 in range(5):
                c = coef[s, p2, j2]
                if c != 0.0:
                    for i in range(15):
                        for d in range(3):
                            T[i, 3 * j2 + d] += c * Hz[i, 3 * p2 + d]
        Hx = np.zeros((27, 27))
        for j in range(9):
            for p in range(5):
                c = coef[s, p, j]
                if c != 0.0:
                    for d in range(3):
                        for col in range(27):
                            Hx[3 * j + d, col] += c * T[3 * p + d, col]
        for j in range(9):
            if ysign[s, j] != 1.0:
                for col in range(27):
                    Hx[3 * j + 1, col] *= ysign[s, j]
                    Hx[col, 3 * j + 1] *= ysign[s, j]
        hess[s] = Hx
    return energy, grad, hess


@nb.njit(cache=True, parallel=True)
def membrane_kernel(x, faces, G, area, lam, mu, t, order):
    """St Venant-Kirchhoff constant-strain triangles: energy (m,), gradient (m, 9), Hessian (m, 9, 9).

    The formulas of :func:`sim.membrane.membrane_energy` (Bonet & Wood section 6.4), one
    triangle per iteration: F = sum_n x_n G_n^T, E = (F^T F - I)/2, S = 2 mu E + lam tr(E) I,
    g_n = A t F S G_n and K_(n i)(k j) = A t [delta_ij G_n.S G_k + mu P_ki P_nj + mu G_n.G_k (F F^T)_ij
    + lam P_ni P_kj] with P_n = F G_n.
    """
    mtri = faces.shape[0]
    energy, grad, hess = _outputs(mtri, 9, order)
    for e in nb.prange(mtri):
        Ft = np.zeros((2, 3))  # F^T = G^T x: rows a, columns the coordinates
        _combine(x, faces[e], G[e].T, Ft)
        F = Ft.T
        C00 = F[0, 0] * F[0, 0] + F[1, 0] * F[1, 0] + F[2, 0] * F[2, 0]
        C11 = F[0, 1] * F[0, 1] + F[1, 1] * F[1, 1] + F[2, 1] * F[2, 1]
        C01 = F[0, 0] * F[0, 1] + F[1, 0] * F[1, 1] + F[2, 0] * F[2, 1]
        E00, E11, E01 = 0.5 * (C00 - 1.0), 0.5 * (C11 - 1.0), 0.5 * C01
        tr = E00 + E11
        At = area[e] * t
        energy[e] = At * (mu * (E00 * E00 + E11 * E11 + 2.0 * E01 * E01) + 0.5 * lam * tr * tr)
        if order == 0:
            continue
        S = np.empty((2, 2))
        S[0, 0] = 2.0 * mu * E00 + lam * tr
        S[1, 1] = 2.0 * mu * E11 + lam * tr
        S[0, 1] = 2.0 * mu * E01
        S[1, 0] = S[0, 1]
        FS = F @ S
        P = np.empty((3, 3))  # P[n] = F G_n
        for nn in range(3):
            for i in range(3):
                grad[e, 3 * nn + i] = At * (FS[i, 0] * G[e, nn, 0] + FS[i, 1] * G[e, nn, 1])
                P[nn, i] = F[i, 0] * G[e, nn, 0] + F[i, 1] * G[e, nn, 1]
        if order == 1:
            continue
        FF = F @ F.T
        for nn in range(3):
            for kk in range(3):
                gsg = 0.0
                gg = 0.0
                for a in range(2):
                    gg += G[e, nn, a] * G[e, kk, a]
                    for b in range(2):
                        gsg += G[e, nn, a] * S[a, b] * G[e, kk, b]
                for i in range(3):
                    for j in range(3):
                        val = mu * P[kk, i] * P[nn, j] + mu * gg * FF[i, j] + lam * P[nn, i] * P[kk, j]
                        if i == j:
                            val += gsg
                        hess[e, 3 * nn + i, 3 * kk + j] = At * val
    return energy, grad, hess


@nb.njit(cache=True)
def scatter_add(data, target, vals, offset):
    """data[target[offset + i]] += vals[i] where the target is >= 0; returns offset + len(vals).

    Assembly of element matrices into a fixed CSR pattern (sim.assembly._sparsity gives the
    targets); serial, since elements share entries.
    """
    for i in range(vals.shape[0]):
        t = target[offset + i]
        if t >= 0:
            data[t] += vals[i]
    return offset + vals.shape[0]


@nb.njit(cache=True, inline="always")
def _cross_t(a, Ta, b, Tb, out, Tout):
    """out = a x b and its 12 directional derivatives Tout (3, 12) from Ta, Tb."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    for k in range(12):
        Tout[0, k] = Ta[1, k] * b[2] + a[1] * Tb[2, k] - Ta[2, k] * b[1] - a[2] * Tb[1, k]
        Tout[1, k] = Ta[2, k] * b[0] + a[2] * Tb[0, k] - Ta[0, k] * b[2] - a[0] * Tb[2, k]
        Tout[2, k] = Ta[0, k] * b[1] + a[0] * Tb[1, k] - Ta[1, k] * b[0] - a[1] * Tb[0, k]


@nb.njit(cache=True, inline="always")
def _dot_t(a, Ta, b, Tb, Tout):
    """a . b, with its 12 directional derivatives written to Tout (12,)."""
    for k in range(12):
        Tout[k] = (Ta[0, k] * b[0] + a[0] * Tb[0, k] + Ta[1, k] * b[1] + a[1] * Tb[1, k]
                   + Ta[2, k] * b[2] + a[2] * Tb[2, k])
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@nb.njit(cache=True, parallel=True)
def fold_angle_kernel(x0, x1, x2, x3, sigma, order):
    """Fold angle (h,), its gradient (h, 12) and Hessian (h, 12, 12) of every hinge.

    The gradient is Liu & Paulino's closed form (sim.hinge), the Hessian its exact
    forward-mode derivative: every intermediate carries its derivatives along the 12 node
    coordinates (x0, x1, x2, x3), one hinge per iteration.
    """
    h = x0.shape[0]
    phi, grad, hess = _outputs(h, 12, order)
    for s in nb.prange(h):
        rij = np.empty(3)
        rkj = np.empty(3)
        rkl = np.empty(3)
        Tij = np.zeros((3, 12))
        Tkj = np.zeros((3, 12))
        Tkl = np.zeros((3, 12))
        for c in range(3):
            rij[c] = x2[s, c] - x0[s, c]
            rkj[c] = x1[s, c] - x0[s, c]
            rkl[c] = x1[s, c] - x3[s, c]
            Tij[c, 6 + c] = 1.0
            Tij[c, c] = -1.0
            Tkj[c, 3 + c] = 1.0
            Tkj[c, c] = -1.0
            Tkl[c, 3 + c] = 1.0
            Tkl[c, 9 + c] = -1.0
        m = np.empty(3)
        n = np.empty(3)
        Tm = np.empty((3, 12))
        Tn = np.empty((3, 12))
        _cross_t(rij, Tij, rkj, Tkj, m, Tm)
        _cross_t(rkj, Tkj, rkl, Tkl, n, Tn)
        # signed angle as sim.hinge.fold_angle: e = x1 - x0, nA = e x (x2 - x0) = -m,
        # nB = (x0 - x1) x (x3 - x1) = n; sin ~ e . (nB x nA) = e . (m x n), cos ~ nA . nB = -m . n
        ekj = np.sqrt(rkj[0] ** 2 + rkj[1] ** 2 + rkj[2] ** 2)
        cx = m[1] * n[2] - m[2] * n[1]
        cy = m[2] * n[0] - m[0] * n[2]
        cz = m[0] * n[1] - m[1] * n[0]
        sn = (rkj[0] * cx + rkj[1] * cy + rkj[2] * cz) / ekj
        cs = -(m[0] * n[0] + m[1] * n[1] + m[2] * n[2])
        phi[s] = np.arctan2(sn, cs)
        if order == 0:
            continue
        Tk2 = np.empty(12)
        kj2 = _dot_t(rkj, Tkj, rkj, Tkj, Tk2)
        kj = np.sqrt(kj2)
        Tmm = np.empty(12)
        Tnn = np.empty(12)
        mm = _dot_t(m, Tm, m, Tm, Tmm)
        nn = _dot_t(n, Tn, n, Tn, Tnn)
        sm = kj / mm
        snn = kj / nn
        Tdij = np.empty(12)
        Tdkl = np.empty(12)
        dij = _dot_t(rij, Tij, rkj, Tkj, Tdij)
        dkl = _dot_t(rkl, Tkl, rkj, Tkj, Tdkl)
        a = dij / kj2
        b = dkl / kj2
        g = np.empty((4, 3))
        for c in range(3):
            g2 = sigma * m[c] * sm
            g3 = -sigma * n[c] * snn
            g[2, c] = g2
            g[3, c] = g3
            g[0, c] = g2 * (a - 1.0) - g3 * b
            g[1, c] = g3 * (b - 1.0) - g2 * a
        for q in range(4):
            for c in range(3):
                grad[s, 3 * q + c] = g[q, c]
        if order == 1:
            continue
        Tg = np.empty((4, 3, 12))
        for k in range(12):
            dkj = 0.5 * Tk2[k] / kj
            Tsm = (dkj - sm * Tmm[k]) / mm
            Tsn = (dkj - snn * Tnn[k]) / nn
            Ta = (Tdij[k] - a * Tk2[k]) / kj2
            Tb = (Tdkl[k] - b * Tk2[k]) / kj2
            for c in range(3):
                g2 = g[2, c]
                g3 = g[3, c]
                T2 = sigma * (Tm[c, k] * sm + m[c] * Tsm)
                T3 = -sigma * (Tn[c, k] * snn + n[c] * Tsn)
                Tg[2, c, k] = T2
                Tg[3, c, k] = T3
                Tg[0, c, k] = T2 * (a - 1.0) + g2 * Ta - T3 * b - g3 * Tb
                Tg[1, c, k] = T3 * (b - 1.0) + g3 * Tb - T2 * a - g2 * Ta
        for q in range(4):
            for c in range(3):
                for k in range(12):
                    hess[s, 3 * q + c, k] = Tg[q, c, k]
        for i in range(12):
            for j in range(i + 1, 12):
                v = 0.5 * (hess[s, i, j] + hess[s, j, i])
                hess[s, i, j] = v
                hess[s, j, i] = v
    return phi, grad, hess
