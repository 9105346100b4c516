"""Fold relaxation: the few body triangles a deformation still turns over, smoothed out
locally (issue 11).

The deformation (``core/deform.py``) is linear and smooth, but where sub-millimetre triangles
meet (the eye and mouth corners) or a field falls steeply to its domain's edge, a large move
can still turn a few triangles over. ``FoldRelaxation`` then replaces the displacement X
(n, 3) mm of the vertices S around them by the harmonic interpolation of the displacement
around S (Botsch & Sorkine 2008; L the cotangent Laplacian of the prototype's body):

    L_SS X_S = −L_S,rest X_rest

S is the folded triangles' corners grown ring by ring (from MIN_RINGS to MAX_RINGS), less the
landmark vertices and the vertices still at their rest position; the smallest S that leaves
no triangle turned wins. Where none does, the vertices are returned as given (the guards then
refuse or warn). A deterministic function of the vertices, so undo and session replay stay
exact; landmark vertices and everything at rest are never changed, and a fold-free shape
costs one check of the moved triangles.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .variational import cotan_laplacian

MIN_RINGS = 2
MAX_RINGS = 6


class FoldRelaxation:
    """``relaxed(V)``: (N, 3) vertices ``V`` with their turned body triangles relaxed away,
    and the body triangles still turned.

    ``guards`` (``constraints.Guards``) says which triangles are turned over."""

    def __init__(self, proto, guards):
        self.guards = guards
        self.n_body = len(proto.groups["body"])               # the first n_body vertices
        self.V0 = proto.vertices[:self.n_body]
        self.faces = proto.body_faces
        self.pinned = np.zeros(self.n_body, bool)
        self.pinned[proto.landmarks["vertex"].to_numpy()] = True

    @cached_property
    def _laplacian(self) -> sp.csr_matrix:
        """(n_body, n_body) cotangent Laplacian of the rest body (built on the first fold)."""
        return cotan_laplacian(self.V0, self.faces)[0]

    @cached_property
    def _adjacency(self) -> sp.csr_matrix:
        """(n_body, n_body) 1 where two vertices share a triangle (and on the diagonal)."""
        f = self.faces
        rows, cols = np.repeat(f, 3, axis=1).ravel(), np.tile(f, (1, 3)).ravel()
        return sp.csr_matrix((np.ones(rows.size), (rows, cols)),
                             shape=(self.n_body, self.n_body))

    def relaxed(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (N, 3) mm, turned (k,)): ``V`` (N, 3) mm itself when no body triangle is
        turned over, else a relaxed copy (module docstring); and the indices of the body
        faces the result still turns over (``Guards.turned``: empty unless no ring cured)."""
        folded = self.guards.turned(V)
        if not folded.size:
            return V, folded
        X = V[:self.n_body] - self.V0
        movable = ~self.pinned & (X != 0).any(axis=1)
        grown = np.zeros(self.n_body, bool)
        grown[self.faces[folded].ravel()] = True
        for rings in range(1, MAX_RINGS + 1):
            grown = (self._adjacency @ grown.astype(float)) > 0
            if rings < MIN_RINGS:
                continue
            free = np.flatnonzero(grown & movable)
            if not free.size:
                break
            out = V.copy()
            out[free] = self.V0[free] + self._harmonic(X, free)
            still = self.guards.turned(out)
            if not still.size:
                return out, still
        return V, folded

    def _harmonic(self, X: np.ndarray, free: np.ndarray) -> np.ndarray:
        """(len(free), 3) mm: the harmonic displacement of ``free`` vertices with every
        other body vertex's displacement X (n_body, 3) held."""
        from scipy.sparse.linalg import spsolve

        L = self._laplacian[free]
        held = np.ones(self.n_body, bool)
        held[free] = False
        rhs = -(L[:, held] @ X[held])
        return np.asarray(spsolve(L[:, free].tocsc(), rhs)).reshape(len(free), 3)
