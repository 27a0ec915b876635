"""Numerical degrees of freedom of a panel-hinge mesh: the nullity of its constraint Jacobian.

The count and its gap are docs/geometry.md §10.3.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fabgen.geometry.weld import glued_vertices

__all__ = ["DofResult", "constraint_jacobian", "glued_mesh", "is_determined", "numerical_dof"]


@dataclass(frozen=True)
class DofResult:
    """Internal degrees of freedom at one state.

    Attributes:
        dof: nullity of the Jacobian minus the 6 rigid motions.
        smallest_kept: smallest singular value counted as non-zero, relative to the largest.
        largest_dropped: largest singular value counted as zero, relative to the largest (0
            where the constraints are independent and the nullity is the count of unknowns).
        exact: False when ``dof`` is only a lower bound (the sparse count of a null space
            larger than its block, as of a flat sheet).
        determined: False when the spectrum has no gap that tells the null space from
            round-off (see :func:`is_determined`): then ``dof`` is a guess, to be counted
            again at a better-conditioned state.
    """

    dof: int
    smallest_kept: float
    largest_dropped: float
    exact: bool = True
    determined: bool = True


#: Up to this many unknowns the singular values are computed densely (exact); above it the
#: near-null space of J^T J is found by shift-invert Lanczos on the sparse matrix.
DENSE_LIMIT = 300
#: The shift-invert of ``J^T J`` is taken this far (relative to its largest eigenvalue) below
#: zero, where ``J^T J`` minus the shift is positive definite.
SPARSE_SHIFT = 1e-12
_SPARSE_K = 16  # eigenvalues asked for: enough for any mechanism of up to 10 DOF
_SPARSE_RESTARTS = 20  # ARPACK restarts: a count takes one or two, a thrashing one thousands
#: Shift ``d`` of the augmented matrix (relative to J's largest singular value): singular
#: values above it are told apart from zero, and the factors stay accurate (condition 1/d).
AUGMENTED_SHIFT = 1e-14
AUGMENTED_ITERATIONS = 20
_BLOCK = 24  # vectors iterated: room for 16 beyond the rigid motions and one DOF
_SETTLED = 16  # the smallest values whose change is watched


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


def numerical_dof(
    vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray, noise: float = 1.0
) -> DofResult:
    """Internal DOF at a state: ``3 n - rank(J) - 6`` (infinitesimal, so take a generic state).

    Args:
        vertices: ``(n, 3)`` float, mm.
        faces: ``(f, 4)`` int.
        edges: ``(e, 2)`` int.
        noise: factor (>= 1) by which the round-off of the Jacobian exceeds that of a
            well-shaped model at the origin (``verify.dof_noise``): a mechanism's singular
            value is round-off up to :data:`ZERO_SV` times it.
    """
    jac = constraint_jacobian(vertices, faces, edges)
    floor = ZERO_SV * max(noise, 1.0)
    if jac.shape[1] <= DENSE_LIMIT:
        result = _dense_dof(jac.toarray(), floor)
    else:
        result = _sparse_dof(jac, floor)
    return replace(result, determined=is_determined(result, floor))


def is_determined(result: DofResult, floor: float) -> bool:
    """Whether a count's cut is a gap between round-off and genuine singular values.

    It is when everything dropped lies below the round-off ``floor``, everything kept above
    it, and the two sides are :data:`MIN_GAP` apart; a lower bound (``exact`` False) is
    determined where it already rules out one DOF. A nearly flat state of a long, thin
    sheet has none: its genuine singular values run down into round-off in even steps
    (3e-13 to 2e-9 on a 402-panel zig-zag strip folded 1 degree, where the same strip at
    90 degrees has none below 7.5e-9).
    """
    if not result.exact:
        return result.dof > 1
    kept, dropped = result.smallest_kept, result.largest_dropped
    return result.dof >= 0 and dropped < floor <= kept and kept >= MIN_GAP * dropped


def _dense_dof(jac: np.ndarray, floor: float = 0.0) -> DofResult:
    sv = np.linalg.svd(jac, compute_uv=False)
    cols = jac.shape[1]
    sv = np.concatenate([sv, np.zeros(max(cols - len(sv), 0))])
    rank = cols - _zero_count(sv / sv[0], floor or ZERO_SV)
    dropped = sv[rank] / sv[0] if rank < cols else 0.0
    return DofResult(
        dof=cols - rank - 6,
        smallest_kept=float(sv[rank - 1] / sv[0]),
        largest_dropped=float(dropped),
    )


def _sparse_dof(jac, floor: float = 0.0) -> DofResult:
    """Nullity from J's singular values on the span of the smallest eigenvectors of ``J^T J``
    (shift-invert Lanczos), or where that span cannot resolve them, of the augmented matrix.

    BLAS runs on one thread here: ARPACK's many small products on ``3 n`` vectors gain
    nothing from threads but their start-up (several times slower on two busy cores), and a
    threaded sum's order depends on the thread count, so the figures would depend on the
    machine.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _sparse_dof_one_thread(jac, floor or ZERO_SV)


def _sparse_dof_one_thread(jac, floor: float) -> DofResult:
    from scipy.sparse.linalg import eigsh

    gram = (jac.T @ jac).tocsc()
    # the largest eigenvalue only sets the scale: three digits are plenty (and ten times faster)
    top = float(
        eigsh(gram, k=1, which="LA", return_eigenvectors=False, v0=_start(gram), tol=1e-3)[0]
    )
    sv = _gram_singular_values(jac, gram, top)
    complete = True
    if sv is None or sv[-1] < NONZERO_SV or np.any((sv >= floor) & (sv < NONZERO_SV)):
        sv, complete = _augmented_singular_values(jac, top)
    zeros = _zero_count(sv, floor)
    if zeros == len(sv) or not complete:
        # a null space larger than the block (a flat sheet), or a block that did not settle:
        # its values below the floor are a lower bound of the count (J's singular values on
        # a subspace are at least its own)
        low = int(np.sum(sv < floor))
        return DofResult(dof=low - 6, smallest_kept=0.0, largest_dropped=0.0, exact=False)
    dropped = float(sv[zeros - 1]) if zeros else 0.0
    return DofResult(dof=zeros - 6, smallest_kept=float(sv[zeros]), largest_dropped=dropped)


def _start(gram) -> np.ndarray:
    # ARPACK starts from a random vector unless given one: a fixed start keeps reports
    # byte-identical from run to run
    return np.linspace(1.0, 2.0, gram.shape[0])


def _gram_singular_values(jac, gram, top: float) -> np.ndarray | None:
    """J's singular values on the span of the smallest eigenvectors of ``J^T J``.

    Fast, but an eigenvalue of ``J^T J`` is only known to eps times the largest: singular
    values below about 1e-8 are one cluster with the zeros, from which Lanczos takes any 16.
    So the answer holds only where the span reaches past that cluster (its largest value at
    least :data:`NONZERO_SV`) and has nothing between round-off and genuine; the caller
    checks that. None where ARPACK does not converge (a cluster wider than the span).
    """
    from scipy.sparse import identity
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh, splu

    shifted = (gram + SPARSE_SHIFT * top * identity(gram.shape[0])).tocsc()
    lu = splu(shifted)
    inverse = LinearOperator(shifted.shape, matvec=lu.solve, dtype=float)
    try:
        _, vec = eigsh(
            shifted,
            k=_SPARSE_K,
            sigma=0.0,
            which="LM",
            v0=_start(gram),
            OPinv=inverse,
            maxiter=_SPARSE_RESTARTS,
        )
    except ArpackNoConvergence:
        return None
    # Lanczos may return a vector more than once: take the span, not the vectors
    u, s, _ = np.linalg.svd(vec, full_matrices=False)
    return _singular_values(jac, u[:, s > 1e-6 * s.max()], top)


def _augmented_singular_values(jac, top: float) -> tuple[np.ndarray, bool]:
    """J's smallest singular values by block inverse iteration on the augmented matrix.

    ``K = [[-d I, J], [J^T, d I]]`` (J scaled to a largest singular value of 1) has
    eigenvalues ``+-sqrt(s^2 + d^2)`` for J's singular values ``s``, and the lower half of
    ``K^-1 [0; v]`` is ``d (J^T J + d^2)^-1 v``: the shift-invert of ``J^T J`` without
    forming it, so singular values are resolved down to ``d`` (:data:`AUGMENTED_SHIFT`, below
    any floor) rather than to the square root of eps. Its factors are about three times
    those of ``J^T J``, so it serves where the fast count cannot.

    Returns:
        The ascending relative singular values of J on the block's span, and whether they
        settled within :data:`AUGMENTED_ITERATIONS`.
    """
    from scipy import sparse
    from scipy.sparse.linalg import splu

    scaled = (jac / np.sqrt(top)).tocsr()
    m, n = scaled.shape
    d = AUGMENTED_SHIFT
    aug = sparse.bmat([[-d * sparse.identity(m), scaled], [scaled.T, d * sparse.identity(n)]])
    lu = splu(aug.tocsc())
    # a fixed seed keeps the figures byte-identical from run to run
    block = np.linalg.qr(np.random.default_rng(0).standard_normal((n, _BLOCK)))[0]
    top_rhs = np.zeros((m, _BLOCK))
    previous = None
    for _ in range(AUGMENTED_ITERATIONS):
        block = np.linalg.qr(lu.solve(np.vstack([top_rhs, block]))[m:])[0]
        sv = np.linalg.svd(scaled @ block, compute_uv=False)[::-1]
        if previous is not None and np.allclose(
            sv[:_SETTLED], previous[:_SETTLED], rtol=1e-3, atol=1e-15
        ):
            return sv, True
        previous = sv
    return sv, False


def _singular_values(jac, basis: np.ndarray, top: float) -> np.ndarray:
    """Singular values of ``J`` on the span of orthonormal ``basis``, ascending, relative."""
    return np.linalg.svd(jac @ basis, compute_uv=False)[::-1] / np.sqrt(top)


def glued_mesh(
    vertices: np.ndarray, faces: np.ndarray, glue: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One vertex for each point glued together: the mesh whose DOF is the assembly's.

    Args:
        vertices: ``(n, 3) float, mm``; faces: ``(f, 4) int``; glue: ``(k, 2) int`` vertex
            pairs (any order, chains merge all their vertices).

    Returns:
        Vertices, faces and edges of the merged mesh (glue-line edges appear once); each
        point keeps the coordinates of its smallest vertex id.
    """
    from fabgen.geometry.mesh import edges_of_faces

    rep = glued_vertices(len(vertices), glue)
    used, merged = np.unique(rep[faces], return_inverse=True)
    merged = merged.reshape(faces.shape)
    return vertices[used], merged, edges_of_faces(merged)[0]


#: Singular values (relative to the largest) below this are round-off, on a model whose
#: coordinates carry no more than their own round-off (exact zeros come out near 1e-16). A
#: mechanism's singular value at rounded coordinates is about ``eps reach / height``, which
#: is ``30 eps`` times ``verify.dof_noise``: this floor is 15 times that. (At 1e-12 a 0.02 mm
#: strip 500 mm out, 2000 times thinner than long, lost its genuine 9.5e-7.)
ZERO_SV = 1e-13
#: ... and above this, genuine: rigid panels of any aspect stay above it.
NONZERO_SV = 1e-6
#: A cut is a gap when the smallest kept singular value is at least this many times the
#: largest dropped one (round-off scatters over a decade or two; the property tests' cuts
#: are all over 2e5 apart but on a nearly flat thin sheet, where there is no gap).
MIN_GAP = 100.0


def _zero_count(sv: np.ndarray, floor: float = ZERO_SV) -> int:
    """How many of the smallest singular values (relative to the largest) are zero.

    Exact zeros come out at round-off, but a genuine singular value can be far below any
    fixed threshold that is safe from round-off: a 0.1 mm strip on a 1000-sample helix has
    one at 5e-7, a cellular block on a curve that turns by 1e-5 rad one at 1e-8 (it is the
    product of the turn and the fold). So between ``floor`` and :data:`NONZERO_SV` the
    spectrum is cut at its widest gap (ratio of neighbours); below ``floor`` all is zero.
    """
    x = np.sort(np.abs(sv))
    floor = min(floor, NONZERO_SV)
    if not len(x) or x[0] >= NONZERO_SV:
        return 0
    if x[-1] < floor:
        return len(x)
    tiny = np.maximum(x, 1e-300)  # keep ratios finite at exact zeros (padding, or 0.0)
    ratio = tiny[1:] / tiny[:-1]
    # a cut after value i: its lower side must be possibly zero, its upper side possibly not
    allowed = (x[:-1] < NONZERO_SV) & (x[1:] >= floor)
    return int(np.argmax(np.where(allowed, ratio, 0.0))) + 1
