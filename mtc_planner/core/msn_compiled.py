# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The Newton iteration of :mod:`~mtc_planner.core.multiple_shooting`, compiled with numba.

The same algorithm as :meth:`MultipleShooting.solve` with the numpy backend (batch
integration of the segments and their forward-difference sensitivities, exact Newton step,
Deuflhard's error-oriented damping), written as one numba function so that the numba
backend pays no Python overhead per iteration. Three differences, all for speed or
conditioning: the Newton system of a movement without via points is factorised whole
(banded LU, :func:`_band_factor`) instead of condensed; the factorisation is computed once
per Jacobian; and trial points are integrated without sensitivities, the Jacobian being
evaluated after a point is accepted if the kept one contracted slowly (with numpy a batch
costs its fixed overhead whatever its rows, so the numpy iteration integrates a full trial
step with its sensitivities). The tests check the two against each other
(:func:`test_core_mtc_solvers.test_numba_and_numpy_backends_agree`).

Layout of the unknowns and residuals: see :class:`~mtc_planner.core.multiple_shooting.Layout`.
"""

from __future__ import annotations

import numpy as np

from mtc_planner.core import hamiltonian
from mtc_planner.core.free_posture import terminal_residual

__all__ = ['AVAILABLE', 'nodes_compiled', 'solve_compiled']

AVAILABLE = hamiltonian.numba is not None

if AVAILABLE:
    _njit = hamiltonian.numba.njit(cache=True, nogil=True, error_model='numpy')
    _integrate = hamiltonian._integrate_nb

    @_njit
    def _kinematics(q, length, n, pos, jac):
        # Hand position (2,) and Jacobian (2, n) of a planar chain.
        phi = 0.0
        pos[0] = 0.0
        pos[1] = 0.0
        for i in range(n):
            phi += q[i]
            c = np.cos(phi)
            s = np.sin(phi)
            pos[0] += length[i] * c
            pos[1] += length[i] * s
            jac[0, i] = -length[i] * s
            jac[1, i] = length[i] * c
        for i in range(n - 2, -1, -1):
            jac[0, i] += jac[0, i + 1]
            jac[1, i] += jac[1, i + 1]

    @_njit
    def _jt_nu_hessian(q, nu, length, n, jt_nu, hess):
        # J^T nu (n,) and its symmetric derivative T^T diag(w) T, w_k = -L_k e_k . nu.
        phi = 0.0
        tail_w = np.empty(n)
        jt = np.empty(n)
        for i in range(n):
            phi += q[i]
            c = np.cos(phi)
            s = np.sin(phi)
            tail_w[i] = -length[i] * (c * nu[0] + s * nu[1])
            jt[i] = length[i] * (-s * nu[0] + c * nu[1])
        for i in range(n - 2, -1, -1):
            tail_w[i] += tail_w[i + 1]
            jt[i] += jt[i + 1]
        for i in range(n):
            jt_nu[i] = jt[i]
            for j in range(n):
                hess[i, j] = tail_w[max(i, j)]

    @_njit
    def _lu_factor(a, piv):
        # In-place LU factorisation with partial pivoting; returns False if singular.
        size = a.shape[0]
        for col in range(size):
            p = col
            best = abs(a[col, col])
            for r in range(col + 1, size):
                if abs(a[r, col]) > best:
                    best = abs(a[r, col])
                    p = r
            if best == 0.0 or not np.isfinite(best):
                return False
            piv[col] = p
            if p != col:
                for c in range(size):
                    tmp = a[col, c]
                    a[col, c] = a[p, c]
                    a[p, c] = tmp
            for r in range(col + 1, size):
                f = a[r, col] / a[col, col]
                a[r, col] = f
                if f != 0.0:
                    for c in range(col + 1, size):
                        a[r, c] -= f * a[col, c]
        return True

    @_njit
    def _lu_solve(lu, piv, b, x):
        # Solve with a factorisation of _lu_factor; returns False on a non-finite solution.
        size = b.size
        for i in range(size):
            x[i] = b[i]
        # The factorisation swapped whole rows (multipliers too): all swaps first.
        for col in range(size):
            p = piv[col]
            if p != col:
                tmp = x[col]
                x[col] = x[p]
                x[p] = tmp
        for col in range(size):
            for r in range(col + 1, size):
                x[r] -= lu[r, col] * x[col]
        for r in range(size - 1, -1, -1):
            v = x[r]
            for c in range(r + 1, size):
                v -= lu[r, c] * x[c]
            x[r] = v / lu[r, r]
        for r in range(size):
            if not np.isfinite(x[r]):
                return False
        return True

    @_njit
    def _unpack(w, n, P, K, seg_phase, seg_first, phase_steps, x0, duration, bounds, h, t0,
                starts):
        # The unknowns w as phase bounds (P + 2,), segment steps h and start times t0 (K,)
        # and segment start states (K, 6n + 1), the cost entry zero (MultipleShooting._starts).
        m = 6 * n
        bounds[0] = 0.0
        for v in range(P):
            bounds[v + 1] = w[3 * n + m * (K - 1) + 3 * v + 2]
        bounds[P + 1] = duration
        for k in range(K):
            p = seg_phase[k]
            h[k] = (bounds[p + 1] - bounds[p]) / phase_steps[p]
            t0[k] = bounds[p] + seg_first[k] * h[k]
            for i in range(m + 1):
                starts[k, i] = 0.0
        for i in range(3 * n):
            starts[0, i] = x0[i]
            starts[0, 3 * n + i] = w[i]
        for k in range(1, K):
            for i in range(m):
                starts[k, i] = w[3 * n + m * (k - 1) + i]

    @_njit
    def _evaluate(w, jac_wanted, n, P, K, seg_phase, seg_steps, seg_first, phase_steps,
                  via_node, x0, xf, via, duration, scale, via_scale, length, ta, tb, ja, jb,
                  prm, has_force, fd_step, starts, y_end, sens, sens_h, defects, terminal,
                  via_rows, jump_hess, out, free, goal, term_scale, term_jac):
        # Integrate the segments (with sensitivities if jac_wanted) and form the residuals.
        # out[0] = merit, out[1] = largest scaled residual, out[2] += rhs evaluations.
        # With a free final posture (free) the terminal conditions are those of
        # free_posture.terminal_residual at the hand goal, their Jacobian in term_jac.
        m = 6 * n
        nn = m + 1
        bounds = np.empty(P + 2)
        h = np.empty(K)
        t0 = np.empty(K)
        _unpack(w, n, P, K, seg_phase, seg_first, phase_steps, x0, duration, bounds, h, t0,
                starts)
        with_h = 1 if P > 0 else 0
        if jac_wanted:
            rows = 0
            for k in range(K):
                rows += 1 + (3 * n if k == 0 else m) + with_h
        else:
            rows = K
        y0 = np.empty((rows, nn))
        hh = np.empty(rows)
        steps = np.empty(rows, dtype=np.int64)
        seg_row = np.empty(K, dtype=np.int64)
        eps = np.empty(rows)
        r = 0
        for k in range(K):
            seg_row[k] = r
            for i in range(nn):
                y0[r, i] = starts[k, i]
            hh[r] = h[k]
            steps[r] = seg_steps[k]
            r += 1
            if jac_wanted:
                first = 3 * n if k == 0 else 0
                for comp in range(first, m):
                    for i in range(nn):
                        y0[r, i] = starts[k, i]
                    e = fd_step * max(abs(starts[k, comp]), scale[comp])
                    y0[r, comp] += e
                    eps[r] = e
                    hh[r] = h[k]
                    steps[r] = seg_steps[k]
                    r += 1
                if with_h:
                    for i in range(nn):
                        y0[r, i] = starts[k, i]
                    eps[r] = fd_step * h[k]
                    hh[r] = h[k] + eps[r]
                    steps[r] = seg_steps[k]
                    r += 1
        ends = np.empty((rows, nn))
        dummy = np.empty((1, 1, 1))
        # The sensitivities' rows (with their own copy of the nominal one) may use a cheaper
        # scheme (ja, jb) than the residuals: the Jacobian then is that of a nearby map,
        # which costs contraction, not accuracy (the residuals, and so the solution, are
        # those of ta, tb).
        split = jac_wanted and not (ja.shape == ta.shape and np.all(ja == ta))
        if jac_wanted:
            _integrate(y0, hh, steps, ja, jb, ends, dummy, False, n, prm, has_force)
        else:
            _integrate(y0, hh, steps, ta, tb, ends, dummy, False, n, prm, has_force)
        nrhs = 0
        for i in range(rows):
            nrhs += steps[i] * (jb.size if jac_wanted else tb.size)
        if split:
            y0n = np.empty((K, nn))
            for k in range(K):
                for i in range(nn):
                    y0n[k, i] = starts[k, i]
            _integrate(y0n, h, seg_steps, ta, tb, y_end, dummy, False, n, prm, has_force)
            for k in range(K):
                nrhs += seg_steps[k] * tb.size
        else:
            for k in range(K):
                for i in range(nn):
                    y_end[k, i] = ends[seg_row[k], i]
        out[2] += nrhs
        finite = True
        for k in range(K):
            for i in range(nn):
                if not (np.isfinite(y_end[k, i]) and np.isfinite(starts[k, i])):
                    finite = False
        if not finite:
            out[0] = np.inf
            out[1] = np.inf
            return
        if jac_wanted:
            for k in range(K):
                base = seg_row[k]
                r = base + 1
                first = 3 * n if k == 0 else 0
                for a in range(m):
                    for b in range(m):
                        sens[k, a, b] = 0.0
                for comp in range(first, m):
                    for a in range(m):
                        sens[k, a, comp] = (ends[r, a] - ends[base, a]) / eps[r]
                    r += 1
                if with_h:
                    for a in range(m):
                        sens_h[k, a] = (ends[r, a] - ends[base, a]) / eps[r]
        # Residuals: defects (with the via jumps), terminal state, via conditions.
        for k in range(K - 1):
            for i in range(m):
                defects[k, i] = y_end[k, i] - starts[k + 1, i]
        jt_nu = np.empty(n)
        hess = np.empty((n, n))
        pos = np.empty(2)
        jac = np.empty((2, n))
        for v in range(P):
            k = via_node[v]
            nu = w[3 * n + m * (K - 1) + 3 * v:3 * n + m * (K - 1) + 3 * v + 2]
            _jt_nu_hessian(y_end[k - 1, 0:n], nu, length, n, jt_nu, hess)
            for i in range(n):
                defects[k - 1, 3 * n + i] += jt_nu[i]
                for j in range(n):
                    jump_hess[v, i, j] = hess[i, j]
        if free:
            base = 3 * n + m * (K - 1) + 3 * P
            terminal_residual(y_end[K - 1], w[base:base + 2], goal, n, prm, has_force,
                              jac_wanted, terminal, term_jac)
        else:
            for i in range(3 * n):
                terminal[i] = y_end[K - 1, i] - xf[i]
        for v in range(P):
            k = via_node[v]
            _kinematics(starts[k, 0:n], length, n, pos, jac)
            nu0 = w[3 * n + m * (K - 1) + 3 * v]
            nu1 = w[3 * n + m * (K - 1) + 3 * v + 1]
            vx = 0.0
            vy = 0.0
            for i in range(n):
                vx += jac[0, i] * starts[k, n + i]
                vy += jac[1, i] * starts[k, n + i]
            via_rows[v, 0] = pos[0] - via[v, 0]
            via_rows[v, 1] = pos[1] - via[v, 1]
            via_rows[v, 2] = nu0 * vx + nu1 * vy
        merit = 0.0
        biggest = 0.0
        for k in range(K - 1):
            for i in range(m):
                x = defects[k, i] / scale[i]
                merit += x * x
                biggest = max(biggest, abs(x))
        for i in range(terminal.size):
            x = terminal[i] / term_scale[i]
            merit += x * x
            biggest = max(biggest, abs(x))
        for v in range(P):
            for i in range(3):
                x = via_rows[v, i] / via_scale[i]
                merit += x * x
                biggest = max(biggest, abs(x))
        if not (np.isfinite(merit) and np.isfinite(biggest)):
            out[0] = np.inf
            out[1] = np.inf
            return
        out[0] = 0.5 * merit
        out[1] = biggest

    @_njit
    def _condense(w, n, P, K, seg_phase, phase_steps, via_node, length, starts, y_end, sens,
                  sens_h, jump_hess, free, term_jac, amaps, lu, piv, via_lin):
        # The residual-independent part of the condensed Newton system at the Jacobian's
        # point (starts, y_end, sens, sens_h, jump_hess, term_jac at w): the node
        # corrections' dependence A_k on dz = (dpsi0, (dnu_v, dt_v) per via point, dmu if
        # free), amaps (K, 6n, nz); the reduced matrix, factorised (lu, piv; rows: the
        # terminal conditions, then three per via point); per via point J (2n), J^T nu (n)
        # and (d(J^T nu)/dq) theta_dot (n) at its node, via_lin (P, 4n). Returns False if
        # the reduced matrix is singular. Computed once per Jacobian: a correction for new
        # residuals is then a recursion of vectors (_correction).
        m = 6 * n
        nfree = 2 if free else 0
        nz = 3 * n + 3 * P + nfree
        nt = 3 * n + nfree
        dh = np.zeros((P + 1, nz))
        for v in range(P):
            col = 3 * n + 3 * v + 2
            dh[v, col] += 1.0 / phase_steps[v]
            dh[v + 1, col] -= 1.0 / phase_steps[v + 1]
        for a in range(m):
            for c in range(nz):
                amaps[0, a, c] = 0.0
        for i in range(3 * n):
            amaps[0, 3 * n + i, i] = 1.0
        a_end = np.zeros((m, nz))
        is_via = np.full(K + 1, -1, dtype=np.int64)
        for v in range(P):
            is_via[via_node[v]] = v
        pos = np.empty(2)
        jac = np.empty((2, n))
        tmp_row = np.empty(nz)
        for k in range(K):
            # a_end = sens_k amaps_k (+ sens_h_k dh_p); explicit loops (numba compiles them
            # far faster than array expressions).
            p = seg_phase[k]
            for a in range(m):
                for c in range(nz):
                    sa = 0.0
                    for j in range(m):
                        sa += sens[k, a, j] * amaps[k, j, c]
                    if P > 0:
                        sa += sens_h[k, a] * dh[p, c]
                    a_end[a, c] = sa
            if k == K - 1:
                break
            v = is_via[k + 1]
            if v >= 0:
                for i in range(n):
                    for c in range(nz):
                        add = 0.0
                        for j in range(n):
                            add += jump_hess[v, i, j] * a_end[j, c]
                        tmp_row[c] = add
                    for c in range(nz):
                        a_end[3 * n + i, c] += tmp_row[c]
                _kinematics(y_end[k, 0:n], length, n, pos, jac)
                for i in range(n):
                    a_end[3 * n + i, 3 * n + 3 * v] += jac[0, i]
                    a_end[3 * n + i, 3 * n + 3 * v + 1] += jac[1, i]
            for a in range(m):
                for c in range(nz):
                    amaps[k + 1, a, c] = a_end[a, c]
        for i in range(nz):
            for c in range(nz):
                lu[i, c] = 0.0
        if free:
            for i in range(nt):
                for j in range(m):
                    d = term_jac[i, j]
                    if d != 0.0:
                        for c in range(nz):
                            lu[i, c] += d * a_end[j, c]
                for c in range(nfree):
                    lu[i, 3 * n + 3 * P + c] += term_jac[i, m + c]
        else:
            for i in range(3 * n):
                for c in range(nz):
                    lu[i, c] = a_end[i, c]
        jt_nu = np.empty(n)
        hess = np.empty((n, n))
        for v in range(P):
            k = via_node[v]
            q = starts[k, 0:n]
            qd = starts[k, n:2 * n]
            nu = w[3 * n + m * (K - 1) + 3 * v:3 * n + m * (K - 1) + 3 * v + 2]
            _kinematics(q, length, n, pos, jac)
            _jt_nu_hessian(q, nu, length, n, jt_nu, hess)
            row = nt + 3 * v
            for i in range(n):
                hqd = 0.0
                for j in range(n):
                    hqd += hess[i, j] * qd[j]
                via_lin[v, i] = jac[0, i]
                via_lin[v, n + i] = jac[1, i]
                via_lin[v, 2 * n + i] = jt_nu[i]
                via_lin[v, 3 * n + i] = hqd
            for c in range(nz):
                s0 = 0.0
                s1 = 0.0
                s2 = 0.0
                for i in range(n):
                    s0 += jac[0, i] * amaps[k, i, c]
                    s1 += jac[1, i] * amaps[k, i, c]
                    s2 += via_lin[v, 3 * n + i] * amaps[k, i, c] + jt_nu[i] * amaps[k, n + i, c]
                lu[row, c] = s0
                lu[row + 1, c] = s1
                lu[row + 2, c] = s2
            vx = 0.0
            vy = 0.0
            for i in range(n):
                vx += jac[0, i] * qd[i]
                vy += jac[1, i] * qd[i]
            lu[row + 2, 3 * n + 3 * v] += vx
            lu[row + 2, 3 * n + 3 * v + 1] += vy
        return _lu_factor(lu, piv)

    @_njit
    def _correction(n, P, K, via_node, sens, jump_hess, free, term_jac, amaps, lu, piv,
                    via_lin, defects, terminal, via_rows, step):
        # The condensed Newton correction for the residuals (defects, terminal, via_rows,
        # possibly of a trial point) with the Jacobian condensed by _condense. The residual
        # part b_k of the node corrections dY_k = A_k dz + b_k: b_0 = 0, b_k+1 = G_k b_k +
        # d_k, G_k the segment sensitivity with the via jumps' linearisation.
        m = 6 * n
        nfree = 2 if free else 0
        nz = 3 * n + 3 * P + nfree
        nt = 3 * n + nfree
        bmaps = np.zeros((K, m))
        b_end = np.empty(m)
        is_via = np.full(K + 1, -1, dtype=np.int64)
        for v in range(P):
            is_via[via_node[v]] = v
        for k in range(K):
            for a in range(m):
                sb = 0.0
                for j in range(m):
                    sb += sens[k, a, j] * bmaps[k, j]
                b_end[a] = sb
            if k == K - 1:
                break
            v = is_via[k + 1]
            if v >= 0:
                for i in range(n):
                    add_b = 0.0
                    for j in range(n):
                        add_b += jump_hess[v, i, j] * b_end[j]
                    b_end[3 * n + i] += add_b
            for a in range(m):
                bmaps[k + 1, a] = b_end[a] + defects[k, a]
        rhs = np.zeros(nz)
        if free:
            for i in range(nt):
                acc = terminal[i]
                for j in range(m):
                    acc += term_jac[i, j] * b_end[j]
                rhs[i] = -acc
        else:
            for i in range(3 * n):
                rhs[i] = -(terminal[i] + b_end[i])
        for v in range(P):
            k = via_node[v]
            row = nt + 3 * v
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            for i in range(n):
                b0 += via_lin[v, i] * bmaps[k, i]
                b1 += via_lin[v, n + i] * bmaps[k, i]
                b2 += via_lin[v, 3 * n + i] * bmaps[k, i] + via_lin[v, 2 * n + i] * bmaps[
                    k, n + i]
            rhs[row] = -(via_rows[v, 0] + b0)
            rhs[row + 1] = -(via_rows[v, 1] + b1)
            rhs[row + 2] = -(via_rows[v, 2] + b2)
        zsol = np.empty(nz)
        if not _lu_solve(lu, piv, rhs, zsol):
            return False
        for i in range(3 * n):
            step[i] = zsol[i]
        for k in range(1, K):
            for i in range(m):
                acc = bmaps[k, i]
                for c in range(nz):
                    acc += amaps[k, i, c] * zsol[c]
                step[3 * n + m * (k - 1) + i] = acc
        for v in range(P):
            for i in range(3):
                step[3 * n + m * (K - 1) + 3 * v + i] = zsol[3 * n + 3 * v + i]
        for c in range(nfree):
            step[3 * n + m * (K - 1) + 3 * P + c] = zsol[3 * n + 3 * P + c]
        return True

    @_njit
    def _band_put(ab, kv, i, j, value):
        # A[i, j] in LAPACK's band storage with room for the pivoting's fill (kv = kl + ku).
        ab[kv + i - j, j] = value

    @_njit
    def _band_factor(n, K, sens, free, term_jac, ab, piv, kl, ku):
        # The full Newton matrix of a movement without via points, unknowns and rows in the
        # order of w: psi0, Y_1 .. Y_K-1, mu; rows the defects, then the terminal
        # conditions. Block bidiagonal, so banded (kl = 9n, ku = 3n + 2), and factorised by
        # banded LU with partial pivoting (LAPACK's dgbtf2): unlike the condensed system,
        # whose matrix is the product of all segment sensitivities (exp(rate t_f): 1e25 for
        # the four-link arm's 58 /s), its conditioning is that of one segment's.
        m = 6 * n
        nf = 2 if free else 0
        size = 3 * n + m * (K - 1) + nf
        nt = 3 * n + nf
        kv = kl + ku
        for r in range(ab.shape[0]):
            for c in range(size):
                ab[r, c] = 0.0
        for k in range(K - 1):
            row = m * k
            first = 3 * n if k == 0 else 0
            col = 0 if k == 0 else 3 * n + m * (k - 1)
            for a in range(m):
                for b in range(first, m):
                    _band_put(ab, kv, row + a, col + b - first, sens[k, a, b])
                _band_put(ab, kv, row + a, 3 * n + m * k + a, -1.0)
        row = m * (K - 1)
        first = 3 * n if K == 1 else 0
        col = 0 if K == 1 else 3 * n + m * (K - 2)
        for i in range(nt):
            for b in range(first, m):
                acc = 0.0
                if free:
                    for j in range(m):
                        acc += term_jac[i, j] * sens[K - 1, j, b]
                else:
                    acc = sens[K - 1, i, b]
                _band_put(ab, kv, row + i, col + b - first, acc)
            for c in range(nf):
                _band_put(ab, kv, row + i, size - nf + c, term_jac[i, m + c])
        ju = 0
        for j in range(size):
            km = min(kl, size - 1 - j)
            jp = 0
            best = abs(ab[kv, j])
            for t in range(1, km + 1):
                if abs(ab[kv + t, j]) > best:
                    best = abs(ab[kv + t, j])
                    jp = t
            piv[j] = j + jp
            if best == 0.0 or not np.isfinite(best):
                return False
            ju = max(ju, min(j + ku + jp, size - 1))
            if jp != 0:
                for c in range(j, ju + 1):
                    tmp = ab[kv + jp - (c - j), c]
                    ab[kv + jp - (c - j), c] = ab[kv - (c - j), c]
                    ab[kv - (c - j), c] = tmp
            inv = 1.0 / ab[kv, j]
            for t in range(1, km + 1):
                ab[kv + t, j] *= inv
            for c in range(j + 1, ju + 1):
                u = ab[kv - (c - j), c]
                if u != 0.0:
                    for t in range(1, km + 1):
                        ab[kv + t - (c - j), c] -= ab[kv + t, j] * u
        return True

    @_njit
    def _band_correction(n, K, free, ab, piv, kl, ku, defects, terminal, step):
        # The Newton correction -A^-1 F with A factorised by _band_factor (dgbtrs).
        m = 6 * n
        nf = 2 if free else 0
        size = 3 * n + m * (K - 1) + nf
        kv = kl + ku
        for k in range(K - 1):
            for a in range(m):
                step[m * k + a] = -defects[k, a]
        for i in range(3 * n + nf):
            step[m * (K - 1) + i] = -terminal[i]
        for j in range(size - 1):
            km = min(kl, size - 1 - j)
            p = piv[j]
            if p != j:
                tmp = step[p]
                step[p] = step[j]
                step[j] = tmp
            for t in range(1, km + 1):
                step[j + t] -= ab[kv + t, j] * step[j]
        for j in range(size - 1, -1, -1):
            step[j] /= ab[kv, j]
            for i in range(max(0, j - kv), j):
                step[i] -= ab[kv + i - j, j] * step[j]
        for j in range(size):
            if not np.isfinite(step[j]):
                return False
        return True

    @_njit
    def _factorise(w, n, P, K, seg_phase, phase_steps, via_node, length, starts, y_end, sens,
                   sens_h, jump_hess, free, term_jac, amaps, lu, piv, via_lin, ab, bpiv, kl,
                   ku):
        # The Jacobian's factorisation: banded when ab has room (movements without via
        # points whose condensed matrix would be ill-conditioned), else condensed.
        if ab.shape[1] > 1:
            return _band_factor(n, K, sens, free, term_jac, ab, bpiv, kl, ku)
        return _condense(w, n, P, K, seg_phase, phase_steps, via_node, length, starts, y_end,
                         sens, sens_h, jump_hess, free, term_jac, amaps, lu, piv, via_lin)

    @_njit
    def _correct(n, P, K, via_node, sens, jump_hess, free, term_jac, amaps, lu, piv, via_lin,
                 ab, bpiv, kl, ku, defects, terminal, via_rows, step):
        # The Newton correction for the residuals (defects, terminal, via_rows).
        if ab.shape[1] > 1:
            return _band_correction(n, K, free, ab, bpiv, kl, ku, defects, terminal, step)
        return _correction(n, P, K, via_node, sens, jump_hess, free, term_jac, amaps, lu, piv,
                           via_lin, defects, terminal, via_rows, step)

    @_njit
    def _rms(x, scale):
        total = 0.0
        for i in range(x.size):
            r = x[i] / scale[i]
            total += r * r
        return np.sqrt(total / x.size)

    @_njit
    def _jacobian_step(w, n, P, K, seg_phase, seg_steps, seg_first, phase_steps, via_node, x0,
                       xf, via, duration, scale, via_scale, length, ta, tb, ja, jb, prm,
                       has_force, fd_step, j_starts, j_end, j_sens, j_sens_h, j_def, j_term,
                       j_via, j_hess, cur, free, goal, term_scale, j_tjac, j_amaps, j_lu,
                       j_piv, j_vlin, j_ab, j_bpiv, kl, ku, step):
        # Evaluate the Jacobian at w (the j_* workspaces; cur as _evaluate's out, its
        # evaluations counted from zero), factorise it and write the Newton step. Returns
        # 1 (done), 4 (non-finite residuals) or 3 (singular system), as the solver's status.
        cur[2] = 0.0
        _evaluate(w, True, n, P, K, seg_phase, seg_steps, seg_first, phase_steps, via_node, x0,
                  xf, via, duration, scale, via_scale, length, ta, tb, ja, jb, prm, has_force,
                  fd_step, j_starts, j_end, j_sens, j_sens_h, j_def, j_term, j_via, j_hess,
                  cur, free, goal, term_scale, j_tjac)
        if not np.isfinite(cur[0]):
            return 4
        if not (_factorise(w, n, P, K, seg_phase, phase_steps, via_node, length, j_starts,
                           j_end, j_sens, j_sens_h, j_hess, free, j_tjac, j_amaps, j_lu, j_piv,
                           j_vlin, j_ab, j_bpiv, kl, ku)
                and _correct(n, P, K, via_node, j_sens, j_hess, free, j_tjac, j_amaps, j_lu,
                             j_piv, j_vlin, j_ab, j_bpiv, kl, ku, j_def, j_term, j_via, step)):
            return 3
        return 1

    @_njit
    def _solve_nb(w, n, P, K, seg_phase, seg_steps, seg_first, phase_steps, via_node, x0, xf,
                  via, duration, scale, via_scale, uscale, length, ta, tb, ja, jb, prm,
                  has_force, fd_step, tol, maxiter, min_damping, max_shrink, theta_reuse,
                  history,
                  y_end_out, free, goal, term_scale, banded):
        # Returns (status, nit, nrhs); w is updated in place, history[i] = (residual, lam).
        # Workspaces: j_* the Jacobian in use and its condensing, evaluated at the iterate
        # w_j (fresh when w_j is the current iterate), r_* the current iterate's end
        # states, t_* a trial point. Trial points are integrated without sensitivities (a
        # twentieth of the rows for three links); the Jacobian is refreshed at an accepted
        # point only when the kept one contracts slowly (theta >= theta_reuse) or fails.
        m = 6 * n
        nn = m + 1
        size = w.size
        kd = max(K - 1, 1)
        pv = max(P, 1)
        nz = 3 * n + 3 * P + (2 if free else 0)
        j_starts = np.empty((K, nn))
        j_end = np.empty((K, nn))
        j_sens = np.zeros((K, m, m))
        j_sens_h = np.zeros((K, m))
        j_def = np.zeros((kd, m))
        nt = term_scale.size
        j_term = np.zeros(nt)
        j_tjac = np.zeros((nt, m + 2))
        j_via = np.zeros((pv, 3))
        j_hess = np.zeros((pv, n, n))
        j_amaps = np.zeros((K, m, nz))
        j_lu = np.zeros((nz, nz))
        j_piv = np.zeros(nz, dtype=np.int64)
        j_vlin = np.zeros((pv, 4 * n))
        kl = 9 * n
        ku = 3 * n + 2
        j_ab = np.zeros((2 * kl + ku + 1, size if banded and P == 0 else 1))
        j_bpiv = np.zeros(size, dtype=np.int64)
        r_end = np.empty((K, nn))
        t_starts = np.empty((K, nn))
        t_end = np.empty((K, nn))
        t_sens = np.zeros((1, 1, 1))
        t_sens_h = np.zeros((1, 1))
        t_tjac = np.zeros((1, 1))
        t_def = np.zeros((kd, m))
        t_term = np.zeros(nt)
        t_via = np.zeros((pv, 3))
        t_hess = np.zeros((pv, n, n))
        cur = np.zeros(3)
        tri = np.zeros(3)
        step = np.zeros(size)
        simple = np.zeros(size)
        work = np.zeros(size)
        trial = np.zeros(size)
        status = _jacobian_step(
            w, n, P, K, seg_phase, seg_steps, seg_first, phase_steps, via_node, x0, xf, via,
            duration, scale, via_scale, length, ta, tb, ja, jb, prm, has_force, fd_step,
            j_starts, j_end, j_sens, j_sens_h, j_def, j_term, j_via, j_hess, cur, free, goal,
            term_scale, j_tjac, j_amaps, j_lu, j_piv, j_vlin, j_ab, j_bpiv, kl, ku, step)
        r_end[:, :] = j_end
        history[0, 0] = cur[1]
        history[0, 1] = 0.0
        nrhs = cur[2]
        nit = 0
        fresh = True
        lam = 1.0
        while status == 1 and cur[1] > tol and nit < maxiter:
            nit += 1
            norm_step = _rms(step, uscale)
            # Keep every phase above (1 - max_shrink) of its duration.
            if P > 0:
                prev_t = 0.0
                prev_d = 0.0
                for v in range(P + 1):
                    t_v = duration if v == P else w[3 * n + m * (K - 1) + 3 * v + 2]
                    d_v = 0.0 if v == P else step[3 * n + m * (K - 1) + 3 * v + 2]
                    ddur = d_v - prev_d
                    if ddur < 0.0:
                        lam = min(lam, max_shrink * (t_v - prev_t) / -ddur)
                    prev_t = t_v
                    prev_d = d_v
            reduced = False
            theta = np.inf
            mu = 0.0
            while True:
                for i in range(size):
                    trial[i] = w[i] + lam * step[i]
                tri[2] = 0.0
                _evaluate(trial, False, n, P, K, seg_phase, seg_steps, seg_first,
                          phase_steps, via_node, x0, xf, via, duration, scale, via_scale,
                          length, ta, tb, ja, jb, prm, has_force, fd_step, t_starts, t_end,
                          t_sens,
                          t_sens_h, t_def, t_term, t_via, t_hess, tri, free, goal,
                          term_scale, t_tjac)
                nrhs += tri[2]
                ok = np.isfinite(tri[0]) and _correct(
                    n, P, K, via_node, j_sens, j_hess, free, j_tjac, j_amaps, j_lu, j_piv,
                    j_vlin, j_ab, j_bpiv, kl, ku, t_def, t_term, t_via, simple)
                if ok:
                    theta = _rms(simple, uscale) / norm_step
                    for i in range(size):
                        work[i] = simple[i] - (1.0 - lam) * step[i]
                    mu = 0.5 * norm_step * lam * lam / max(_rms(work, uscale), 1e-300)
                else:
                    theta = np.inf
                    mu = 0.25 * lam
                if theta >= 1.0 - lam / 4.0 and tri[1] > tol:
                    if not fresh:
                        break
                    lam = min(mu, 0.5 * lam)
                    reduced = True
                    if lam < min_damping:
                        break
                    continue
                if (not reduced) and lam < 1.0 and min(1.0, mu) >= 4.0 * lam:
                    lam = min(1.0, mu)
                    reduced = True
                    continue
                break
            if (not fresh) and theta >= 1.0 - lam / 4.0 and tri[1] > tol:
                # The kept Jacobian no longer contracts: evaluate a fresh one and retry (the
                # same iteration: nothing was accepted).
                nit -= 1
                status = _jacobian_step(
                    w, n, P, K, seg_phase, seg_steps, seg_first, phase_steps, via_node, x0,
                    xf, via, duration, scale, via_scale, length, ta, tb, ja, jb, prm,
                    has_force, fd_step, j_starts, j_end, j_sens, j_sens_h, j_def, j_term,
                    j_via, j_hess, cur, free, goal, term_scale, j_tjac, j_amaps, j_lu, j_piv,
                    j_vlin, j_ab, j_bpiv, kl, ku, step)
                nrhs += cur[2]
                r_end[:, :] = j_end
                fresh = True
                lam = 1.0
                if status != 1:
                    break
                continue
            if lam < min_damping:
                status = 2
                break
            for i in range(size):
                w[i] = trial[i]
            cur[0] = tri[0]
            cur[1] = tri[1]
            r_end[:, :] = t_end
            history[nit, 0] = cur[1]
            history[nit, 1] = lam
            if cur[1] <= tol:
                break
            if theta < theta_reuse and lam == 1.0:
                for i in range(size):
                    step[i] = simple[i]          # keep the Jacobian
                fresh = False
                continue
            status = _jacobian_step(
                w, n, P, K, seg_phase, seg_steps, seg_first, phase_steps, via_node, x0, xf, via,
                duration, scale, via_scale, length, ta, tb, ja, jb, prm, has_force, fd_step,
                j_starts, j_end, j_sens, j_sens_h, j_def, j_term, j_via, j_hess, cur, free, goal,
                term_scale, j_tjac, j_amaps, j_lu, j_piv, j_vlin, j_ab, j_bpiv, kl, ku, work)
            nrhs += cur[2]
            fresh = True
            if status != 1:
                break
            # Deuflhard's prediction of the next damping factor.
            for i in range(size):
                trial[i] = simple[i] - work[i]
            denom = _rms(trial, uscale) * _rms(work, uscale)
            if denom == 0.0:
                lam = 1.0
            else:
                lam = min(1.0, norm_step * _rms(simple, uscale) / denom * lam)
            for i in range(size):
                step[i] = work[i]
        if cur[1] <= tol and np.isfinite(cur[0]):
            status = 0
        y_end_out[:, :] = r_end
        return status, nit, nrhs

    @_njit
    def _nodes_nb(w, n, P, K, seg_phase, seg_steps, seg_first, phase_steps, x0, duration, ta,
                  tb, prm, has_force, node_seg, node_step, phase_end, flow_step, t_out, y_out,
                  dy_out, ddy_out):
        # MultipleShooting._nodes: every step's state at w, the cost summed over the
        # segments, the via times and t_f exact, then the flow derivatives.
        m = 6 * n
        nn = m + 1
        bounds = np.empty(P + 2)
        h = np.empty(K)
        t0 = np.empty(K)
        starts = np.empty((K, nn))
        _unpack(w, n, P, K, seg_phase, seg_first, phase_steps, x0, duration, bounds, h, t0,
                starts)
        kmax = 0
        for k in range(K):
            kmax = max(kmax, seg_steps[k])
        traj = np.empty((K, kmax + 1, nn))
        y_end = np.empty((K, nn))
        _integrate(starts, h, seg_steps, ta, tb, y_end, traj, True, n, prm, has_force)
        before = np.zeros(K)
        for k in range(1, K):
            before[k] = before[k - 1] + traj[k - 1, seg_steps[k - 1], m]
        for r in range(node_seg.size):
            k = node_seg[r]
            j = node_step[r]
            t_out[r] = t0[k] + h[k] * j
            for i in range(nn):
                y_out[r, i] = traj[k, j, i]
            y_out[r, m] += before[k]
        for p in range(P + 1):
            t_out[phase_end[p]] = bounds[p + 1]
        hamiltonian._flow_derivatives_nb(y_out, flow_step, n, prm, has_force, dy_out, ddy_out)


def nodes_compiled(solver, w, flow_step: float):
    """
    Return the node arrays of :meth:`MultipleShooting._nodes` at ``w`` in one compiled call.

    ``flow_step`` (s) is the step of the second-derivative difference
    (:meth:`~mtc_planner.core.result.NodeTrajectory.flow_step`).

    Returns
    -------
    t : ndarray, shape (M,)
        Node times, s.
    y, dy, ddy : ndarray, shape (M, 6n + 1)
        Augmented states and their first and second time derivatives.

    """
    lay, prob = solver.layout, solver.problem
    model = solver.kernels.model
    n = prob.n
    seg, step, ends = lay.node_segment, lay.node_step, lay.phase_end_nodes
    t = np.empty(seg.size)
    y, dy, ddy = (np.empty((seg.size, 6 * n + 1)) for _ in range(3))
    _nodes_nb(w, n, lay.n_via, lay.segments, lay.seg_phase, lay.seg_steps, lay.seg_first,
              lay.phase_steps, np.ascontiguousarray(prob.x0, dtype=float),
              float(prob.duration), solver.tableau.a, solver.tableau.b, model.packed,
              model.has_force, seg, step, ends, float(flow_step), t, y, dy, ddy)
    return t, y, dy, ddy


def solve_compiled(solver, w):
    """
    Run the compiled Newton iteration for a set-up :class:`MultipleShooting` solver.

    Parameters
    ----------
    solver : MultipleShooting
        After ``_setup`` (mesh, scales); its kernels must be the numba backend.
    w : ndarray
        Initial unknowns; updated in place to the last iterate.

    Returns
    -------
    status : int
        As :class:`~mtc_planner.core.result.Status`.
    nit : int
        Newton iterations.
    nrhs : int
        Right-hand-side evaluations.
    history : ndarray, shape (nit + 1, 2)
        Largest scaled residual and damping factor per iterate.
    y_end : ndarray, shape (K, 6n + 1)
        Segment end states at the last iterate.

    """
    lay, prob = solver.layout, solver.problem
    model = solver.kernels.model
    n, P, K = prob.n, lay.n_via, lay.segments
    history = np.zeros((solver.maxiter + 1, 2))
    y_end = np.empty((K, 6 * n + 1))
    via_node = np.array([lay.via_node(v) for v in range(P)], dtype=np.int64)
    status, nit, nrhs = _solve_nb(
        w, n, P, K, lay.seg_phase, lay.seg_steps, lay.seg_first, lay.phase_steps, via_node,
        np.ascontiguousarray(prob.x0, dtype=float), np.ascontiguousarray(prob.xf, dtype=float),
        np.ascontiguousarray(prob.via.reshape(-1, 2), dtype=float), float(prob.duration),
        solver.scale, solver.via_scale, solver.unknown_scale, model.length, solver.tableau.a,
        solver.tableau.b, solver.jacobian_tableau.a, solver.jacobian_tableau.b, model.packed,
        model.has_force, solver.fd_step, solver.tol,
        solver.maxiter, solver.min_damping, solver.max_shrink, solver.theta_reuse, history,
        y_end, bool(prob.free_goal), solver._hand_goal, solver.terminal_scale,
        bool(solver.banded))
    return int(status), int(nit), int(nrhs), history[:nit + 1].copy(), y_end
