"""Numerical degrees of freedom of a panel-hinge mesh: the nullity of its constraint Jacobian."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DofResult", "constraint_jacobian", "glued_mesh", "numerical_dof"]

RANK_TOL = 1e-8  # singular values below this times the largest count as zero


@dataclass(frozen=True)
class DofResult:
    """Internal degrees of freedom at one state.

    Attributes:
        dof: nullity of the Jacobian minus the 6 rigid motions.
        smallest_kept: smallest singular value counted as non-zero, relative to the largest.
        largest_dropped: largest singular value counted as zero, relative to the largest (0
            where the constraints are independent and the nullity is the count of unknowns).
    """

    dof: int
    smallest_kept: float
    largest_dropped: float


def constraint_jacobian(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Jacobian of rigid-panel constraints with respect to the ``3 n`` vertex coordinates.

    Constraints: the length of every edge and of one diagonal per quad (bars), and the
    planarity of every quad (the volume spanned by its corners). Rows are scaled to be
    dimensionless so that one tolerance serves any size.

    Returns:
        ``(m, 3 n) float``.
    """
    n = len(vertices)
    bars = np.vstack([edges, faces[:, [0, 2]]])
    u = vertices[bars[:, 0]] - vertices[bars[:, 1]]
    u /= np.linalg.norm(u, axis=1)[:, None]
    jac = np.zeros((len(bars) + len(faces), 3 * n))
    rows = np.arange(len(bars))
    for k in range(3):
        jac[rows, 3 * bars[:, 0] + k] = u[:, k]
        jac[rows, 3 * bars[:, 1] + k] = -u[:, k]
    v = vertices[faces]
    a, b, c = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], v[:, 3] - v[:, 0]
    scale = np.linalg.norm(np.cross(b, c), axis=1)[:, None]
    grads = [np.cross(b, c), np.cross(c, a), np.cross(a, b)]
    grads = [g / scale for g in grads]
    grads.insert(0, -(grads[0] + grads[1] + grads[2]))
    rows = len(bars) + np.arange(len(faces))
    for corner, g in enumerate(grads):
        for k in range(3):
            np.add.at(jac, (rows, 3 * faces[:, corner] + k), g[:, k])
    return jac


def numerical_dof(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray) -> DofResult:
    """Internal DOF at a state: ``3 n - rank(J) - 6`` (infinitesimal, so take a generic state)."""
    sv = np.linalg.svd(constraint_jacobian(vertices, faces, edges), compute_uv=False)
    cols = 3 * len(vertices)
    sv = np.concatenate([sv, np.zeros(max(cols - len(sv), 0))])
    nonzero = sv > RANK_TOL * sv[0]
    rank = int(nonzero.sum())
    dropped = sv[rank] / sv[0] if rank < cols else 0.0
    return DofResult(
        dof=cols - rank - 6,
        smallest_kept=float(sv[rank - 1] / sv[0]),
        largest_dropped=float(dropped),
    )


def glued_mesh(
    vertices: np.ndarray, faces: np.ndarray, glue: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One vertex for each glued pair: the mesh whose DOF is the assembly's.

    Returns:
        Vertices, faces and edges of the merged mesh (glue-line edges appear once).
    """
    from fabgen.geometry.mesh import edges_of_faces

    rep = np.arange(len(vertices))
    for a, b in glue:
        rep[max(a, b)] = min(rep[a], rep[b])
    used, merged = np.unique(rep[faces], return_inverse=True)
    merged = merged.reshape(faces.shape)
    return vertices[used], merged, edges_of_faces(merged)[0]
