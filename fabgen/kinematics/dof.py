"""Numerical degrees of freedom of a panel-hinge mesh: the nullity of its constraint Jacobian."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DofResult", "constraint_jacobian", "glued_mesh", "numerical_dof"]


@dataclass(frozen=True)
class DofResult:
    """Internal degrees of freedom at one state.

    Attributes:
        dof: nullity of the Jacobian minus the 6 rigid motions.
        smallest_kept: smallest singular value counted as non-zero, relative to the largest.
        largest_dropped: largest singular value counted as zero, relative to the largest (0
            where the constraints are independent and the nullity is the count of unknowns).
        exact: False when ``dof`` is only a lower bound (the sparse count of a large null
            space, as of a flat sheet).
    """

    dof: int
    smallest_kept: float
    largest_dropped: float
    exact: bool = True


#: Up to this many unknowns the singular values are computed densely (exact); above it the
#: smallest eigenvalues of J^T J are found by shift-invert Lanczos on the sparse matrix.
DENSE_LIMIT = 300
#: Eigenvalues of J^T J below this times the largest count as zero (singular values below
#: its square root, 1e-6).
SPARSE_TOL = 1e-12
_SPARSE_K = 16  # eigenvalues asked for: enough for any mechanism of up to 10 DOF


def constraint_jacobian(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray):
    """Jacobian of rigid-panel constraints with respect to the ``3 n`` vertex coordinates.

    Constraints: the length of every edge and of one diagonal per quad (bars), and the
    planarity of every quad (the volume spanned by its corners). Rows are scaled to be
    dimensionless so that one tolerance serves any size.

    Returns:
        ``(m, 3 n)`` scipy sparse CSR matrix.
    """
    from scipy import sparse

    n = len(vertices)
    bars = np.vstack([edges, faces[:, [0, 2]]])
    u = vertices[bars[:, 0]] - vertices[bars[:, 1]]
    u /= np.linalg.norm(u, axis=1)[:, None]
    rows, cols, vals = [], [], []
    bar_rows = np.arange(len(bars))
    for k in range(3):
        rows += [bar_rows, bar_rows]
        cols += [3 * bars[:, 0] + k, 3 * bars[:, 1] + k]
        vals += [u[:, k], -u[:, k]]
    v = vertices[faces]
    a, b, c = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], v[:, 3] - v[:, 0]
    scale = np.linalg.norm(np.cross(b, c), axis=1)[:, None]
    grads = [np.cross(b, c) / scale, np.cross(c, a) / scale, np.cross(a, b) / scale]
    grads.insert(0, -(grads[0] + grads[1] + grads[2]))
    face_rows = len(bars) + np.arange(len(faces))
    for corner, g in enumerate(grads):
        for k in range(3):
            rows.append(face_rows)
            cols.append(3 * faces[:, corner] + k)
            vals.append(g[:, k])
    shape = (len(bars) + len(faces), 3 * n)
    jac = sparse.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape
    )
    return jac.tocsr()  # duplicate entries (shared corners) are summed


def numerical_dof(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray) -> DofResult:
    """Internal DOF at a state: ``3 n - rank(J) - 6`` (infinitesimal, so take a generic state)."""
    jac = constraint_jacobian(vertices, faces, edges)
    if jac.shape[1] <= DENSE_LIMIT:
        return _dense_dof(jac.toarray())
    return _sparse_dof(jac)


def _dense_dof(jac: np.ndarray) -> DofResult:
    sv = np.linalg.svd(jac, compute_uv=False)
    cols = jac.shape[1]
    sv = np.concatenate([sv, np.zeros(max(cols - len(sv), 0))])
    rank = cols - _zero_count((sv / sv[0]) ** 2)
    dropped = sv[rank] / sv[0] if rank < cols else 0.0
    return DofResult(
        dof=cols - rank - 6,
        smallest_kept=float(sv[rank - 1] / sv[0]),
        largest_dropped=float(dropped),
    )


def _sparse_dof(jac) -> DofResult:
    """Nullity from the smallest eigenvalues of ``J^T J``, found around a tiny negative shift.

    BLAS runs on one thread here: ARPACK's many small products on ``3 n`` vectors gain
    nothing from threads but their start-up (several times slower on two busy cores), and a
    threaded sum's order depends on the thread count, so the figures would depend on the
    machine.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _sparse_dof_one_thread(jac)


def _sparse_dof_one_thread(jac) -> DofResult:
    from scipy.sparse import identity
    from scipy.sparse.linalg import eigsh

    gram = (jac.T @ jac).tocsc()
    # ARPACK starts from a random vector unless given one: a fixed start keeps reports
    # byte-identical from run to run
    start = np.linspace(1.0, 2.0, gram.shape[0])
    # the largest eigenvalue only sets the scale: three digits are plenty (and ten times faster)
    top = float(eigsh(gram, k=1, which="LA", return_eigenvectors=False, v0=start, tol=1e-3)[0])
    shift = -SPARSE_TOL * top
    low, vec = eigsh(
        gram - shift * identity(gram.shape[0]), k=_SPARSE_K, sigma=0.0, which="LM", v0=start
    )
    low = low + shift
    zero = np.zeros(len(low), dtype=bool)
    zero[np.argsort(low)[: _zero_count(low / top)]] = True
    if zero.all():
        # a null space this large (a flat sheet) is beyond what Lanczos separates reliably:
        # say how many at least, which already rules out one DOF
        return DofResult(dof=_SPARSE_K - 6, smallest_kept=0.0, largest_dropped=0.0, exact=False)
    # Lanczos may return a zero eigenvalue more than once: count the dimension of the space
    # the zero vectors span, not the vectors.
    basis = np.linalg.svd(vec[:, zero], compute_uv=False) if zero.any() else np.zeros(0)
    nullity = int((basis > 1e-6 * basis.max()).sum()) if len(basis) else 0
    kept = low[~zero]
    dropped = np.sqrt(max(float(low[zero].max()), 0.0) / top) if nullity else 0.0
    smallest = np.sqrt(float(kept.min()) / top) if len(kept) else 0.0
    return DofResult(dof=nullity - 6, smallest_kept=float(smallest), largest_dropped=float(dropped))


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


#: Eigenvalues of ``J^T J`` (relative to the largest) below this are round-off: zero.
ZERO_EIG = 1e-14
#: ... and above this, genuine: rigid panels of any aspect stay above it.
NONZERO_EIG = 1e-12


def _zero_count(eig: np.ndarray) -> int:
    """How many of the smallest eigenvalues of ``J^T J`` (relative to the largest) are zero.

    Exact zeros come out at round-off (``~1e-17``), but a fine, thin mesh has genuine
    eigenvalues far below any fixed threshold that is safe from round-off (a 0.1 mm strip on a
    1000-sample helix: 2.6e-13). So between :data:`ZERO_EIG` and :data:`NONZERO_EIG` the
    spectrum is cut at its widest gap (ratio of neighbours); below it everything is zero.
    """
    x = np.sort(np.abs(eig))
    if not len(x) or x[0] >= NONZERO_EIG:
        return 0
    if x[-1] < ZERO_EIG:
        return len(x)
    floor = np.maximum(x, 1e-20)  # keep ratios finite at exact zeros (padding, or 0.0)
    ratio = floor[1:] / floor[:-1]
    # a cut after value i: its lower side must be possibly zero, its upper side possibly not
    allowed = (x[:-1] < NONZERO_EIG) & (x[1:] >= ZERO_EIG)
    return int(np.argmax(np.where(allowed, ratio, 0.0))) + 1
