"""Compiled (numba) time loop of the coupled vehicle–rail system (see :mod:`coupled`).

Every Newmark step solves rail, vehicle and contact together. Both subsystems are linear for a
given active set (rail supports, bump stops), so their effective equations are condensed onto the
nw contact deflections δ:

    rail:     u = u₀ + Σ_j F_j g_j,      g_j = K_eff⁻¹ N_j (N_j the beam's load vector of wheel j)
    vehicle:  q = q₀ − Σ_j F_j h_j,      h_j = K_v,eff⁻¹ e_j (e_j the wheel's bounce DOF)
    contact:  δ = d₀ − G F,  F = φ(δ),   d₀ = q₀[wheel] − N·u₀ − r,  G_ij = N_i · g_j + h_j[wheel i]

and δ − d₀ + G φ(δ) = 0 is solved by Newton's method (Jacobian I + G diag φ′ ≥ I; G is SPD and φ
monotone, so the root is unique). g_j = Σ_a N_ja K_eff⁻¹ e_a needs the inverse's columns at the 4
DOFs of the element under the wheel: computed by one banded solve each when a wheel enters an
element and cached (a wheel crosses an element every h / (v dt) steps). A step costs one banded
solve of the rail plus 4 nw vector operations (the fused step: see :func:`coupled_block`).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import (
    FUSED_P,
    _factor_rows,
    _fused_load,
    _fused_rows,
    _fused_solve_update,
    _fused_start,
    _history_terms,
    _ldl_solve1_t,
    _mv2_add_t,
    _newmark_update,
    _pack_bands,
    _start_history,
    add_switchables,
    ldl_factor,
    point_load_weights,
    switch_loads_add,
    switch_mv_add,
    update_active,
)


@njit(cache=True, fastmath=True)
def _law(lin, C_H, k_H, F0, d0, delta):
    """Contact force (N) and its derivative dF/dδ (N/m) at deflection δ (m): Hertz C_H δ^1.5 or
    linearised max(0, F0 + k_H (δ − δ0)); 0 while separated."""
    if lin:
        F = F0 + k_H * (delta - d0)
        if F > 0.0:
            return F, k_H
        return 0.0, 0.0
    if delta > 0.0:
        s = np.sqrt(delta)
        return C_H * delta * s, 1.5 * C_H * s
    return 0.0, 0.0


@njit(cache=True, fastmath=True)
def _solve_small(A, b):
    """b ← A⁻¹ b for a small dense A (Gaussian elimination with partial pivoting; A is destroyed)."""
    n = b.shape[0]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            for j in range(k, n):
                A[i, j] -= f * A[k, j]
            b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, n):
            s -= A[k, j] * b[j]
        b[k] = s / A[k, k]


@njit(cache=True, fastmath=True)
def contact_newton(G, dfree, lin, C_H, k_H, F0, d0, delta, F, tol, max_iter):
    """Solve δ = dfree − G φ(δ) for δ (nw,) in place (warm start: its value on entry), F = φ(δ).
    Returns the iterations (max_iter + 1 if not converged to |Δδ| ≤ tol, m)."""
    nw = dfree.shape[0]
    J = np.empty((nw, nw))
    res = np.empty(nw)
    dF = np.empty(nw)
    for it in range(max_iter + 1):
        for i in range(nw):
            F[i], dF[i] = _law(lin[i], C_H[i], k_H[i], F0[i], d0[i], delta[i])
        step = 0.0
        for i in range(nw):
            acc = delta[i] - dfree[i]
            for j in range(nw):
                acc += G[i, j] * F[j]
                J[i, j] = G[i, j] * dF[j]
            J[i, i] += 1.0
            res[i] = -acc
        _solve_small(J, res)
        for i in range(nw):
            delta[i] += res[i]
            step = max(step, abs(res[i]))
        if step <= tol:
            for i in range(nw):
                F[i] = _law(lin[i], C_H[i], k_H[i], F0[i], d0[i], delta[i])[0]
            return it + 1
    return max_iter + 1


@njit(cache=True, fastmath=True)
def _vehicle_inverse(Kv_eff, stop_b, stop_k, stop_on, Kinv):
    """Kinv ← (Kv_eff + Σ_on k_stop b bᵀ)⁻¹."""
    nv = Kv_eff.shape[0]
    A = Kv_eff.copy()
    for s in range(stop_b.shape[0]):
        if stop_on[s]:
            for i in range(nv):
                for j in range(nv):
                    A[i, j] += stop_k[s] * stop_b[s, i] * stop_b[s, j]
    Kinv[:, :] = np.linalg.inv(A)


@njit(cache=True, fastmath=True)
def _element_dofs(node_w, e, d):
    d[0] = node_w[e]
    d[1] = node_w[e] + 1
    d[2] = node_w[e + 1]
    d[3] = node_w[e + 1] + 1


@njit(cache=True, fastmath=True)
def _refresh_columns(LT, invD, dofs, cols, tags, j, tmp):
    """Cache for wheel j the columns of K_eff⁻¹ at ``dofs`` (4,): reuse those it holds (the
    shared node of consecutive elements), solve the others."""
    n = LT.shape[0]
    for a in range(4):
        found = -1
        for b in range(4):
            if tags[j, b] == dofs[a]:
                found = b
        if found >= 0:
            tmp[a, :] = cols[j, found, :]
        else:
            for i in range(n):
                tmp[a, i] = 0.0
            tmp[a, dofs[a]] = 1.0
            _ldl_solve1_t(LT, invD, tmp[a])
    for a in range(4):
        cols[j, a, :] = tmp[a, :]
        tags[j, a] = dofs[a]


@njit(cache=True, fastmath=True)
def _wheel_dots(cols, onmesh, N, b, w):
    """w[j] ← N_j · (K_eff⁻¹ b)[dofs_j] = Σ_a N_ja (cols[j, a] · b) (K_eff⁻¹ is symmetric: its
    cached columns are its rows), the rail deflection under wheel j (m) of the load b (n,)."""
    n = b.shape[0]
    for j in range(cols.shape[0]):
        if not onmesh[j]:
            w[j] = 0.0
            continue
        c0, c1, c2, c3 = cols[j, 0], cols[j, 1], cols[j, 2], cols[j, 3]
        s0 = s1 = s2 = s3 = 0.0
        for i in range(n):
            bi = b[i]
            s0 += c0[i] * bi
            s1 += c1[i] * bi
            s2 += c2[i] * bi
            s3 += c3[i] * bi
        w[j] = N[j, 0] * s0 + N[j, 1] * s1 + N[j, 2] * s2 + N[j, 3] * s3


@njit(cache=True, fastmath=True)
def _vehicle_and_contact(w0, bv, Kvinv, stop_b, stop_onset, stop_k, stop_on, wheel_dofs, N, dofs, onmesh,
                         cols, prof_s, lin, C_H, k_H, F0, d0, F, delta, tol, q0, bvs, G, dfree):
    """The vehicle and contact part of a step, given the free rail deflections under the wheels w0
    (nw,) m (the rail's solution without contact forces) and the vehicle's effective load bv (nv,):
    the vehicle's free displacement q0 (with the bump stops ``stop_on``), the compliance G, the
    contact forces F and deflections δ (Newton, warm start), then q0 with the contact forces.
    Returns (bump-stop switches, 1 if the contact Newton did not converge else 0)."""
    nv = q0.shape[0]
    nw = w0.shape[0]
    for i in range(nv):
        bvs[i] = bv[i]
    for k in range(stop_b.shape[0]):
        if stop_on[k]:
            for i in range(nv):
                bvs[i] += stop_k[k] * stop_onset[k] * stop_b[k, i]
    for i in range(nv):
        acc = 0.0
        for k in range(nv):
            acc += Kvinv[i, k] * bvs[k]
        q0[i] = acc
    for i in range(nw):
        dfree[i] = q0[wheel_dofs[i]] - w0[i] - prof_s[i]
        for j in range(nw):
            g = Kvinv[wheel_dofs[i], wheel_dofs[j]]
            if onmesh[i] and onmesh[j]:
                for c in range(4):
                    for b in range(4):
                        g += N[i, c] * cols[j, b, dofs[i, c]] * N[j, b]
            G[i, j] = g
    bad = 1 if contact_newton(G, dfree, lin, C_H, k_H, F0, d0, delta, F, tol, 60) > 60 else 0
    for j in range(nw):
        for i in range(nv):
            q0[i] -= F[j] * Kvinv[i, wheel_dofs[j]]
    ch = 0
    for k in range(stop_b.shape[0]):
        dl = 0.0
        for i in range(nv):
            dl += stop_b[k, i] * q0[i]
        if (dl > stop_onset[k]) != stop_on[k]:
            stop_on[k] = not stop_on[k]
            ch += 1
    return ch, bad


@njit(cache=True, fastmath=True)
def coupled_block(nsteps, nc, t0,
                  C, M, Kb, L, D, f_const,
                  sw_dofs, sw_K, sw_C, sw_f0, sw_g, sw_g0, sw_r, active,
                  u, v, a, node_y, node_w,
                  Mv, Cv, Kv, fg, stop_b, stop_onset, stop_k, stop_on, q, qd, qdd, wheel_dofs,
                  y0, speed, prof, lin, C_H, k_H, F0, d0, F, delta,
                  in_contact, n_loss, steps_off, cols, tags,
                  tol, max_iter, out_every, U_out, V_out, A_out, act_out,
                  Q_out, Qd_out, Qdd_out, F_out, D_out, phi=None, allow_fused=True):
    """Advance the coupled system ``nsteps`` Newmark steps from time t0 (s).

    Rail: states u, v, a (n,), ``Kb = K + a0 M + a1 C`` without switchables, L, D its factor with
    the current ``active`` supports (kept by the caller, updated here), constant load f_const (n,).
    Vehicle: dense Mv, Cv, Kv (nv, nv), gravity fg, bump stops (b (ns, nv), onset Δ, k, on flags),
    states q, qd, qdd. Wheel j at y0[j] + speed t (m) on the bounce DOF wheel_dofs[j], with the
    profile prof[s − 1, j] (m, dip positive) at step s; contact law per wheel (lin, C_H, k_H, F0,
    d0); F, delta (nw,) the current contact forces/deflections (warm start). Loss-of-contact
    counters per wheel: in_contact, n_loss (separations), steps_off (steps without contact).
    ``cols`` (nw, 4, n) / ``tags`` (nw, 4) cache K_eff⁻¹ columns (tags −1: empty). Every
    ``out_every`` steps the states go to the next row of the outputs (0 rows: none). Returns
    (active-set changes, unsettled steps, contact steps not converged). ``phi``: the rail's shear
    parameters per element (None or empty: Euler–Bernoulli; :func:`kernels.point_load_weights`).

    A rail without unilateral supports (and a band ≤ FUSED_P) takes the fused linear step of the
    dynamic rail (:func:`kernels._fused_step`): the free deflections under the wheels come from the
    cached columns (:func:`_wheel_dots`) before the solve, and the contact forces join the load of
    that one solve. Otherwise the free solution is solved first, the contact forces' part added
    from the columns, and the supports' active set iterated (also without them if not ``allow_fused``)."""
    n = u.shape[0]
    nv = q.shape[0]
    ns = sw_dofs.shape[0]
    nw = y0.shape[0]
    fused = allow_fused and ns == 0 and M.shape[0] - 1 <= FUSED_P
    MC = _pack_bands(M, C)
    LT = np.empty((n, L.shape[0]))
    invD = np.empty(n)
    _factor_rows(L, D, LT, invD)
    if fused:
        Md, Cd, Lf, Lb, invDf = _fused_rows(M, C, L, D)
        tMp, tCp = np.zeros(n + 2 * FUSED_P), np.zeros(n + 2 * FUSED_P)
        _fused_start(u, v, a, tMp, tCp, nc)
    else:
        Md, Cd, Lf, Lb, invDf = np.empty((0, 0)), np.empty((0, 0)), np.empty((0, 0)), np.empty((0, 0)), np.empty(0)
        tMp, tCp = np.empty(0), np.empty(0)
    Kv_eff = Kv + nc.a0 * Mv + nc.a1 * Cv
    Kvinv = np.empty((nv, nv))
    _vehicle_inverse(Kv_eff, stop_b, stop_k, stop_on, Kvinv)
    tmpM, tmpC = np.empty(n), np.empty(n)
    _start_history(u, v, a, tmpM, tmpC, nc)
    base = np.zeros(n)
    sol = np.zeros(n)
    rhs2, tmp2, vnew2 = np.empty((n, 1)), np.empty((n, 1)), np.empty((n, 1))
    work = np.empty_like(Kb)
    bv, bvs, q0, hmv, hcv = np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv)
    N = np.empty((nw, 4))
    dofs = np.empty((nw, 4), np.int64)
    onmesh = np.empty(nw, np.bool_)
    ctmp = np.empty((4, n))
    G = np.empty((nw, nw))
    dfree = np.empty(nw)
    w0 = np.empty(nw)
    changes, unsettled, unconverged, k_out = 0, 0, 0, 0
    for s in range(1, nsteps + 1):
        t = t0 + s * nc.dt
        for j in range(nw):
            e = point_load_weights(node_y, y0[j] + speed * t, N[j], phi)
            _element_dofs(node_w, e, dofs[j])
            onmesh[j] = N[j, 0] != 0.0 or N[j, 2] != 0.0
            if onmesh[j] and not (tags[j, 0] == dofs[j, 0] and tags[j, 2] == dofs[j, 2]):
                _refresh_columns(LT, invD, dofs[j], cols, tags, j, ctmp)
        for k in range(nv):
            hmv[k], hcv[k] = _history_terms(q[k], qd[k], qdd[k], nc)
        for i in range(nv):
            acc = fg[i]
            for k in range(nv):
                acc += Mv[i, k] * hmv[k] + Cv[i, k] * hcv[k]
            bv[i] = acc
        if fused:
            for i in range(n):
                base[i] += f_const[i]           # base is zero here (_fused_solve_update zeroes it)
            _fused_load(Md, Cd, base, tMp, tCp)
            _wheel_dots(cols, onmesh, N, base, w0)
            for it in range(max_iter + 1):
                ch_v, bad = _vehicle_and_contact(w0, bv, Kvinv, stop_b, stop_onset, stop_k, stop_on, wheel_dofs,
                                                 N, dofs, onmesh, cols, prof[s - 1], lin, C_H, k_H, F0, d0,
                                                 F, delta, tol, q0, bvs, G, dfree)
                unconverged += bad
                if ch_v == 0:
                    break
                changes += ch_v
                if it == max_iter:
                    unsettled += 1
                    break
                _vehicle_inverse(Kv_eff, stop_b, stop_k, stop_on, Kvinv)
            for j in range(nw):
                if onmesh[j]:
                    for c in range(4):
                        base[dofs[j, c]] += F[j] * N[j, c]
            _fused_solve_update(Lf, Lb, invDf, base, u, v, a, tMp, tCp, nc)
        else:
            for i in range(n):
                base[i] = f_const[i]
            _mv2_add_t(MC, tmpM, tmpC, base)
            for it in range(max_iter + 1):
                for i in range(n):
                    sol[i] = base[i]
                if ns > 0:
                    for i in range(n):
                        rhs2[i, 0] = 0.0
                        tmp2[i, 0] = tmpC[i]
                    switch_mv_add(sw_dofs, sw_C, active, tmp2, rhs2, 1.0)
                    switch_loads_add(sw_dofs, sw_f0, active, rhs2)
                    for i in range(n):
                        sol[i] += rhs2[i, 0]
                _ldl_solve1_t(LT, invD, sol)
                for i in range(nw):
                    w = 0.0
                    if onmesh[i]:
                        for c in range(4):
                            w += N[i, c] * sol[dofs[i, c]]
                    w0[i] = w
                ch_v, bad = _vehicle_and_contact(w0, bv, Kvinv, stop_b, stop_onset, stop_k, stop_on, wheel_dofs,
                                                 N, dofs, onmesh, cols, prof[s - 1], lin, C_H, k_H, F0, d0,
                                                 F, delta, tol, q0, bvs, G, dfree)
                unconverged += bad
                for j in range(nw):
                    if onmesh[j] and F[j] != 0.0:
                        f0, f1, f2, f3 = F[j] * N[j, 0], F[j] * N[j, 1], F[j] * N[j, 2], F[j] * N[j, 3]
                        for i in range(n):
                            sol[i] += f0 * cols[j, 0, i] + f1 * cols[j, 1, i] + f2 * cols[j, 2, i] + f3 * cols[j, 3, i]
                ch_r = 0
                if ns > 0:
                    for i in range(n):
                        rhs2[i, 0] = sol[i]
                        vnew2[i, 0] = nc.a1 * (sol[i] - u[i]) - nc.a4 * v[i] - nc.a5 * a[i]
                    ch_r = update_active(sw_dofs, sw_g, sw_g0, sw_r, sw_K, sw_C, sw_f0, rhs2, vnew2, active)
                if ch_r + ch_v == 0:
                    break
                changes += ch_r + ch_v
                if it == max_iter:
                    unsettled += 1
                    break
                if ch_r > 0:
                    work[:, :] = Kb
                    add_switchables(work, sw_dofs, sw_K, active, 1.0)
                    add_switchables(work, sw_dofs, sw_C, active, nc.a1)
                    ldl_factor(work, L, D)
                    _factor_rows(L, D, LT, invD)
                    for j in range(nw):
                        for c in range(4):
                            tags[j, c] = -1
                        if onmesh[j]:
                            _refresh_columns(LT, invD, dofs[j], cols, tags, j, ctmp)
                if ch_v > 0:
                    _vehicle_inverse(Kv_eff, stop_b, stop_k, stop_on, Kvinv)
            _newmark_update(sol, u, v, a, tmpM, tmpC, nc)
        for i in range(nv):
            an = nc.a0 * (q0[i] - q[i]) - nc.a2 * qd[i] - nc.a3 * qdd[i]
            qd[i] = qd[i] + nc.dt * ((1.0 - nc.gamma) * qdd[i] + nc.gamma * an)
            q[i] = q0[i]
            qdd[i] = an
        for j in range(nw):
            on = F[j] > 0.0
            if in_contact[j] and not on:
                n_loss[j] += 1
            in_contact[j] = on
            if not on:
                steps_off[j] += 1
        if U_out.shape[0] > 0 and s % out_every == 0:
            U_out[k_out] = u
            V_out[k_out] = v
            A_out[k_out] = a
            act_out[k_out] = active
            Q_out[k_out] = q
            Qd_out[k_out] = qd
            Qdd_out[k_out] = qdd
            F_out[k_out] = F
            D_out[k_out] = delta
            k_out += 1
    return changes, unsettled, unconverged
