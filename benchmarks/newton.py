"""A general Newton-Raphson fold of a panel-hinge mesh, as rigid-origami simulators do it.

The baseline against which ``benchmarks/run.py`` times the closed-form motion of
:func:`fabgen.kinematics.assembly.fold_structure`. The unknowns are the ``3 n`` vertex
coordinates; the equations are

* the rigid-panel constraints of :func:`fabgen.kinematics.dof.constraint_jacobian`: the length
  of every edge and of one diagonal per quad equal to the crease pattern's, and every quad
  planar (the volume its corners span, divided by ``|b x c|``, i.e. a distance in mm);
* the fold angle of the driver crease equal to the wanted one (times the crease's length, so
  that the residual is in mm like the others);
* 6 pinned coordinates of the driver's left face (3 of one corner, 2 of the next, 1 of a
  third), at their designed place, which removes the rigid motions exactly as the closed form
  does (it keeps that face where it is designed).

Each state is solved from the previous one by Gauss-Newton steps (the system is square up to
redundant equations, so at a solution this is Newton's method): the sparse least-squares
step comes from the normal equations ``J^T J dx = -J^T r`` solved by a sparse direct solver
(``scipy.sparse.linalg.spsolve``), until the largest residual and the largest step are both
below ``tol`` (mm).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.kinematics.dof import constraint_jacobian

__all__ = ["NewtonResult", "newton_fold"]


@dataclass(frozen=True)
class NewtonResult:
    """States found by Newton's method.

    Attributes:
        vertices: ``(s, n, 3) float, mm``, in the order of the driver angles asked for.
        iterations: ``(s,) int``: Newton steps per state (substeps included).
        residual: ``(s,) float, mm``: the largest residual at the end of each state.
        converged: ``(s,) bool``.
        seconds: wall time of the whole solve.
    """

    vertices: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    seconds: float


def _hinge(cp: CreasePattern) -> tuple[int, int, int, int]:
    """Driver edge ``(a, b)`` as its left face runs it, and a wing vertex of each face."""
    topo = topology(cp.faces, cp.n_vertices)
    e = cp.driver_edge
    a, b = (int(x) for x in topo.edges[e])
    left, right = int(topo.left_face[e]), int(topo.right_face[e])

    def wing(face: int) -> int:
        # the corner of the quad opposite the edge's midpoint (farthest from the hinge line)
        ids = [int(v) for v in cp.faces[face] if v not in (a, b)]
        p, q = cp.vertices_2d[a], cp.vertices_2d[b]
        d = (q - p) / np.linalg.norm(q - p)

        def dist(v: int) -> float:
            r = cp.vertices_2d[v] - p
            return abs(r[0] * d[1] - r[1] * d[0])

        return max(ids, key=dist)

    return a, b, wing(left), wing(right)


def _dihedral(x: np.ndarray, a: int, b: int, c: int, d: int) -> tuple[float, np.ndarray]:
    """Signed dihedral at hinge ``a-b`` between triangles ``(a, b, c)`` and ``(b, a, d)``.

    Returns the angle (rad, in ``(-pi, pi]``, 0 when flat) and its gradient with respect to
    the 12 coordinates of ``a, b, c, d`` (the standard bar-and-hinge formulas).
    """
    pa, pb, pc, pd = x[a], x[b], x[c], x[d]
    e = pb - pa
    le = np.linalg.norm(e)
    n1 = np.cross(e, pc - pa)  # normal of the left triangle
    n2 = np.cross(pd - pa, e)  # normal of the right triangle (same side when flat)
    s1, s2 = n1 @ n1, n2 @ n2
    sin = np.cross(n1, n2) @ e / le
    cos = n1 @ n2
    theta = float(np.arctan2(sin, cos))
    # gradient (e.g. Tachi, Freeform Origami; Liu & Paulino's bar-and-hinge model)
    gc = -le / s1 * n1
    gd = -le / s2 * n2
    ta = (pc - pa) @ e / le**2
    tb = (pd - pa) @ e / le**2
    ga = -(1 - ta) * gc - (1 - tb) * gd
    gb = -ta * gc - tb * gd
    return theta, np.concatenate([ga, gb, gc, gd])


def newton_fold(
    cp: CreasePattern,
    driver_angles: np.ndarray,
    *,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> NewtonResult:
    """Solve the folded states of a one-sheet pattern for driver fold angles, state by state.

    Args:
        cp: a single-sheet crease pattern.
        driver_angles: ``(s,) float, rad``: signed fold angles of ``cp.driver_edge``, in the
            order they are solved (each from the solution of the one before; the first from
            the designed state).
        tol: mm: largest residual and largest step at convergence.
        max_iter: Newton steps allowed per state.
    """
    start = time.perf_counter()
    n = cp.n_vertices
    flat = np.column_stack([cp.vertices_2d, np.zeros(n)])
    bars = np.vstack([cp.edges, cp.faces[:, [0, 2]]])
    rest = np.linalg.norm(flat[bars[:, 0]] - flat[bars[:, 1]], axis=1)
    faces = cp.faces
    a, b, c, d = _hinge(cp)
    hinge_cols = np.concatenate([3 * v + np.arange(3) for v in (a, b, c, d)])
    length = float(rest[np.flatnonzero((bars[:, 0] == min(a, b)) & (bars[:, 1] == max(a, b)))[0]])

    # the measured dihedral's sign against fabgen's convention (valley positive)
    theta0, _ = _dihedral(cp.vertices_3d, a, b, c, d)
    sign = 1.0 if theta0 * cp.fold_angle[cp.driver_edge] >= 0 else -1.0

    # pins: 3 coordinates of a, the 2 of b across the hinge line's main axis, 1 of the wing c
    x0 = cp.vertices_3d.astype(float).copy()
    axis = int(np.argmax(np.abs(x0[b] - x0[a])))
    normal = np.cross(x0[b] - x0[a], x0[c] - x0[a])
    c_axis = int(np.argmax(np.abs(normal)))
    pins = np.array(
        [3 * a, 3 * a + 1, 3 * a + 2]
        + [3 * b + k for k in range(3) if k != axis]
        + [3 * c + c_axis]
    )
    pin_values = x0.ravel()[pins]

    pin_rows = sparse.csr_matrix(
        (np.ones(len(pins)), (np.arange(len(pins)), pins)), shape=(len(pins), 3 * n)
    )

    def residual(x: np.ndarray, target: float) -> np.ndarray:
        u = x[bars[:, 0]] - x[bars[:, 1]]
        r_bar = np.linalg.norm(u, axis=1) - rest
        v = x[faces]
        p, q, w = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], v[:, 3] - v[:, 0]
        bc = np.cross(q, w)
        r_face = np.einsum("ij,ij->i", p, bc) / np.linalg.norm(bc, axis=1)
        theta, _ = _dihedral(x, a, b, c, d)
        r_drive = length * (sign * theta - target)
        r_pin = x.ravel()[pins] - pin_values
        return np.concatenate([r_bar, r_face, [r_drive], r_pin])

    def jacobian(x: np.ndarray) -> sparse.csr_matrix:
        core = constraint_jacobian(x, faces, cp.edges)
        _, grad = _dihedral(x, a, b, c, d)
        drive = sparse.csr_matrix(
            (sign * length * grad, (np.zeros(12, dtype=int), hinge_cols)), shape=(1, 3 * n)
        )
        return sparse.vstack([core, drive, pin_rows], format="csr")

    def solve(x: np.ndarray, target: float) -> tuple[np.ndarray, int, float, bool]:
        """Newton from ``x``; stops early when the residual blows up (not converging)."""
        first = None
        for it in range(1, max_iter + 1):
            r = residual(x, target)
            size = float(np.abs(r).max())
            first = size if first is None else first
            if not np.isfinite(size) or size > 1e3 * max(first, tol):
                return x, it, size, False
            jac = jacobian(x)
            jt = jac.T.tocsr()
            step = spsolve((jt @ jac).tocsc(), -(jt @ r))
            if not np.all(np.isfinite(step)):
                return x, it, np.inf, False
            x = x + step.reshape(n, 3)
            if np.abs(step).max() < tol:
                size = float(np.abs(residual(x, target)).max())
                return x, it, size, size < tol
        size = float(np.abs(residual(x, target)).max())
        return x, max_iter, size, size < tol

    angles = np.asarray(driver_angles, dtype=float)
    out = np.zeros((len(angles), n, 3))
    iters = np.zeros(len(angles), dtype=int)
    res = np.zeros(len(angles))
    ok = np.zeros(len(angles), dtype=bool)
    x = x0
    previous = float(cp.fold_angle[cp.driver_edge])
    for s, target in enumerate(angles):
        # continuation: where Newton does not converge from the previous state, take the
        # step in 2, 4, ... substeps (what simulators do near the fully folded state)
        for pieces in (1, 2, 4, 8, 16, 32, 64):
            y, done, total = x, True, 0
            for k in range(1, pieces + 1):
                y, it, size, conv = solve(y, previous + (target - previous) * k / pieces)
                total += it
                if not conv:
                    done = False
                    break
            iters[s] += total
            if done:
                break
        x, previous = y, float(target)
        res[s] = size
        ok[s] = done
        out[s] = x
    return NewtonResult(out, iters, res, ok, time.perf_counter() - start)
