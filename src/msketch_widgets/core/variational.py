"""Linear variational surface operators (Botsch & Sorkine 2008): the cotangent Laplacian, the
lumped mass and the precomputed biharmonic interpolation the deformer's wires are made of.

A biharmonic field x minimises the discrete bilaplacian energy ½ xᵀ Q x, Q = Lᵀ M⁻¹ L, with x
fixed on the handle vertices and zero on every vertex outside the domain; Q's two-ring stencil
makes the field fall to zero with zero slope at the domain's edge (Jacobson et al. 2011).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def cotan_laplacian(vertices: np.ndarray, faces: np.ndarray) -> tuple[sp.csr_matrix,
                                                                       sp.csr_matrix]:
    """(L, M): the (n, n) cotangent Laplacian (positive semi-definite, rows sum to 0) and the
    (n, n) diagonal lumped (barycentric) mass, mm², of the triangle mesh ``vertices`` (n, 3)
    mm, ``faces`` (F, 3) int."""
    n = len(vertices)
    v = vertices[faces]                                   # (F, 3 corners, 3)
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, o = (k + 1) % 3, (k + 2) % 3, k             # edge (i, j) opposite corner o
        a, b = v[:, i] - v[:, o], v[:, j] - v[:, o]
        cot = (a * b).sum(1) / np.maximum(np.linalg.norm(np.cross(a, b), axis=1), 1e-12)
        rows += [faces[:, i], faces[:, j]]
        cols += [faces[:, j], faces[:, i]]
        vals += [-0.5 * cot, -0.5 * cot]
    rows, cols, vals = map(np.concatenate, (rows, cols, vals))
    off = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    L = off - sp.diags(np.asarray(off.sum(axis=1)).ravel())
    area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    mass = np.bincount(faces.ravel(), np.repeat(area / 3, 3), minlength=n)
    return L.tocsr(), sp.diags(mass).tocsr()


def bilaplacian(vertices: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """(n, n) Q = Lᵀ M⁻¹ L, the discrete bilaplacian energy of the mesh (mm⁻²)."""
    L, M = cotan_laplacian(vertices, faces)
    inv_mass = sp.diags(1.0 / np.maximum(M.diagonal(), 1e-12))
    return (L.T @ inv_mass @ L).tocsr()


def interpolation(Q: sp.csr_matrix, free: np.ndarray, handles: np.ndarray,
                  values: np.ndarray) -> np.ndarray:
    """(len(free), k) values on the ``free`` vertices of the field minimising xᵀ Q x (Q: the
    Laplacian L for a harmonic field, the bilaplacian for a biharmonic one) that equals
    ``values`` (len(handles), k) on ``handles`` and 0 on every other vertex: the solution of
    Q_ff x_f = −Q_fh values (one sparse LU factorisation, k right-hand sides; Q_ff is
    symmetric positive definite, so it is ordered and pivoted as such: about 3× faster)."""
    Qf = Q[free]
    from scipy.sparse.linalg import splu   # only when the fields are built (cold cache)

    lu = splu(Qf[:, free].tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    rhs = -(Qf[:, handles] @ values)
    return lu.solve(np.asarray(rhs, dtype=float))
