"""Euler–Bernoulli Hermite cubic beam elements and symmetric banded assembly.

Conventions (SI): coordinate y along the beam (m); DOFs per node are the deflection w (m, positive
downward, i.e. into the support) and the rotation θ = dw/dy (rad). Element matrices act on
[w1, θ1, w2, θ2]. Global matrices are kept in LAPACK lower band form: ``ab[k, j] = A[j + k, j]``
for k = 0..p (p the half-bandwidth).
"""
from __future__ import annotations

import numpy as np


def bending_stiffness(EI, h):
    """Element bending stiffness matrices, shape (ne, 4, 4), for EI (N m²) and length h (m)."""
    EI = np.asarray(EI, float)
    h = np.asarray(h, float)
    c = (EI / h**3)[:, None, None]
    hh = h[:, None, None]
    base = np.array([[12.0, 6.0, -12.0, 6.0],
                     [6.0, 4.0, -6.0, 2.0],
                     [-12.0, -6.0, 12.0, -6.0],
                     [6.0, 2.0, -6.0, 4.0]])
    return c * base * _hpow(hh)


def consistent_mass(mu, h):
    """Consistent element matrix of a distributed quantity ``mu`` per metre (kg/m for mass,
    N/m² for a Winkler foundation, N s/m² for a distributed damper): ∫ mu Nᵀ N dy."""
    mu = np.asarray(mu, float)
    h = np.asarray(h, float)
    c = (mu * h / 420.0)[:, None, None]
    hh = h[:, None, None]
    base = np.array([[156.0, 22.0, 54.0, -13.0],
                     [22.0, 4.0, 13.0, -3.0],
                     [54.0, 13.0, 156.0, -22.0],
                     [-13.0, -3.0, -22.0, 4.0]])
    return c * base * _hpow(hh)


def _hpow(hh):
    """Powers of h that go with the rotational DOFs (1, 3) of a 4x4 element matrix."""
    p = np.array([0, 1, 0, 1])
    return hh ** (p[:, None] + p[None, :])


def shape_integral(h):
    """∫ N dy over an element, shape (ne, 4): consistent load of a unit distributed load."""
    h = np.asarray(h, float)
    return np.stack([h / 2, h**2 / 12, h / 2, -h**2 / 12], axis=1)


def shape_values(xi, h):
    """Hermite shape functions N(ξ) for ξ = (y - y1)/h in [0, 1], shape (..., 4)."""
    xi = np.asarray(xi, float)
    h = np.asarray(h, float)
    x2, x3 = xi * xi, xi * xi * xi
    return np.stack([1 - 3 * x2 + 2 * x3, h * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, h * (x3 - x2)], axis=-1)


def partial_shape_integral(h, xa, xb):
    """∫ N dy over the part ξ ∈ [xa, xb] of elements of length h (for loads spread over a width)."""
    def prim(x):
        return np.stack([x - x**3 + x**4 / 2, h * (x**2 / 2 - 2 * x**3 / 3 + x**4 / 4),
                         x**3 - x**4 / 2, h * (x**4 / 4 - x**3 / 3)], axis=-1)
    return (prim(np.asarray(xb, float)) - prim(np.asarray(xa, float))) * np.asarray(h, float)[..., None]


def mesh_between(keypoints, max_h):
    """Node coordinates: every interval between sorted ``keypoints`` split into equal elements of
    length ≤ ``max_h``. Key points (supports, load points, property jumps) are always nodes."""
    kp = np.unique(np.asarray(keypoints, float))
    nodes = [kp[:1]]
    for a, b in zip(kp[:-1], kp[1:]):
        n = max(1, int(np.ceil((b - a) / max_h - 1e-9)))
        nodes.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(nodes)


class BandAssembler:
    """Accumulates element matrices into a symmetric lower band matrix of given size/bandwidth."""

    def __init__(self, n, p):
        self.n, self.p = n, p

    def zeros(self):
        return np.zeros((self.p + 1, self.n))

    def add(self, ab, dofs, ke):
        """Add element matrices ``ke`` (ne, d, d) at global ``dofs`` (ne, d) (lower triangle only)."""
        dofs = np.asarray(dofs)
        d = dofs.shape[1]
        for a in range(d):
            for b in range(d):
                r, c = dofs[:, a], dofs[:, b]
                m = r >= c
                if not np.any(m):
                    continue
                if np.any(r[m] - c[m] > self.p):
                    raise ValueError("element couples DOFs beyond the half-bandwidth")
                np.add.at(ab, (r[m] - c[m], c[m]), ke[m, a, b])
        return ab

    def add_diagonal(self, ab, dofs, values):
        np.add.at(ab, (np.zeros(len(dofs), int), np.asarray(dofs)), values)
        return ab


def band_to_dense(ab):
    """Dense symmetric matrix from lower band storage (for tests and eigenvalue checks)."""
    p1, n = ab.shape
    A = np.zeros((n, n))
    for k in range(p1):
        idx = np.arange(n - k)
        A[idx + k, idx] = ab[k, : n - k]
        A[idx, idx + k] = ab[k, : n - k]
    return A


def band_matvec(ab, x):
    """y = A x for symmetric lower band ``ab`` and x of shape (n,) or (n, m)."""
    p1, n = ab.shape
    x2 = x.reshape(n, -1)
    y = ab[0][:, None] * x2
    for k in range(1, p1):
        d = ab[k, : n - k][:, None]
        y[k:] += d * x2[: n - k]
        y[: n - k] += d * x2[k:]
    return y.reshape(x.shape)


def element_dofs_from_nodes(node_w):
    """Element DOF table (ne, 4) from each node's w DOF index (θ is the next DOF)."""
    node_w = np.asarray(node_w)
    return np.stack([node_w[:-1], node_w[:-1] + 1, node_w[1:], node_w[1:] + 1], axis=1)


def nodal_internal_forces(dofs, Ke, fe, u, v=None, Ce=None, a=None, Me=None):
    """Bending moment M (N m, sagging positive: M = -EI w'') and shear V = dM/dy (N) at the nodes.

    Element end forces are recovered from element equilibrium, ``Ke u_e + Ce v_e + Me a_e - fe``,
    so distributed foundation, inertia and loads inside an element are accounted for.
    ``Ke`` (ne, 4, 4) or (..., ne, 4, 4); ``fe`` (..., ne, 4) the loads acting on each element;
    states (..., n). At interior nodes the two adjacent elements' values are averaged (they agree
    unless a point load or moment acts exactly at the node)."""
    ue = u[..., dofs]
    fint = np.einsum("...eab,...eb->...ea", Ke, ue) - fe
    if Ce is not None and v is not None:
        fint = fint + np.einsum("...eab,...eb->...ea", Ce, v[..., dofs])
    if Me is not None and a is not None:
        fint = fint + np.einsum("...eab,...eb->...ea", Me, a[..., dofs])
    shape = fint.shape[:-2] + (fint.shape[-2] + 1,)
    M = np.zeros(shape)
    V = np.zeros(shape)
    cnt = np.zeros(shape[-1])
    M[..., :-1] += fint[..., 1]
    M[..., 1:] -= fint[..., 3]
    V[..., :-1] -= fint[..., 0]
    V[..., 1:] += fint[..., 2]
    cnt[:-1] += 1
    cnt[1:] += 1
    return M / cnt, V / cnt
