"""One DOF for glued sheets: each sheet folds in closed form, the glue places it.

See docs/geometry.md §6.4 (glued sheets) and Tachi 2011 §4.3.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from fabgen.geometry.mesh import CreasePattern, Motion, topology
from fabgen.geometry.unique import sorted_unique
from fabgen.kinematics.degree4 import CONSISTENCY_TOL, KinematicsError
from fabgen.kinematics.motion import (
    FoldedStates,
    assemble,
    fold_motion,
    motion_coefficients,
    rigid_fit,
)

__all__ = [
    "SHEET_RATIO_TOL",
    "fold_angles",
    "fold_structure",
    "motion_solver",
    "sheet_pattern",
    "structure_coefficients",
]

#: How far from +-1 the ratio of two sheets' driver folds (in tan(rho/2)) may be: glued
#: sheets of these patterns fold their creases by equal magnitudes. As loose as a vertex
#: relation (:data:`CONSISTENCY_TOL`): this refuses sheets that are not one mechanism, and the
#: glue gap (``verify``, with tolerances scaled to the model's round-off) says how exact they
#: are. At 1e-9, a 0.05 mm block 470 mm from the origin was refused for its round-off.
SHEET_RATIO_TOL = CONSISTENCY_TOL


def sheet_pattern(cp: CreasePattern, sheet: int) -> tuple[CreasePattern, np.ndarray]:
    """One sheet as a crease pattern of its own, and its vertices' ids in ``cp``."""
    faces = cp.faces[cp.face_sheet == sheet]
    ids = sorted_unique(faces)
    local = np.searchsorted(ids, faces)
    topo = topology(local, len(ids))
    key = {(int(a), int(b)): e for e, (a, b) in enumerate(cp.edges)}
    glob = np.array([key[tuple(sorted((int(ids[a]), int(ids[b]))))] for a, b in topo.edges])
    driver = int(np.nonzero(glob == cp.sheet_drivers[sheet])[0][0])
    sub = CreasePattern(
        vertices_2d=cp.vertices_2d[ids],
        vertices_3d=cp.vertices_3d[ids],
        faces=local,
        edges=topo.edges,
        assignment=cp.assignment[glob],
        fold_angle=cp.fold_angle[glob],
        curve_vertices=[],
        driver_edge=driver,
    )
    return sub, ids


def _sheet_ratio(cp: CreasePattern, sheet: int) -> float:
    """``tan(rho_sheet / 2) / tan(rho_main / 2)`` of the designed state, checked to be +-1."""
    main = np.tan(cp.fold_angle[cp.driver_edge] / 2)
    ratio = np.tan(cp.fold_angle[cp.sheet_drivers[sheet]] / 2) / main
    if abs(abs(ratio) - 1) > SHEET_RATIO_TOL:
        raise KinematicsError(
            f"sheet {sheet} folds its crease by {abs(ratio):.6g} times the main crease's "
            "tan(rho/2); glued sheets need equal folds"
        )
    return float(np.sign(ratio))


def structure_coefficients(cp: CreasePattern) -> np.ndarray:
    """``c_e`` with ``tan(rho_e / 2) = c_e tan(rho_main / 2)`` for every edge of every sheet.

    Only the fold angles, without placing a face: what :func:`fold_structure` folds each
    sheet by, as one array (``(e,) float``; 0 on borders).
    """
    if cp.n_sheets == 1:
        return motion_coefficients(cp, topology(cp.faces, cp.n_vertices))
    key = {(int(a), int(b)): e for e, (a, b) in enumerate(cp.edges)}
    coeff = np.zeros(len(cp.edges))
    for k in range(cp.n_sheets):
        sub, ids = sheet_pattern(cp, k)
        glob = [key[tuple(sorted((int(ids[a]), int(ids[b]))))] for a, b in sub.edges]
        sub_coeff = motion_coefficients(sub, topology(sub.faces, sub.n_vertices))
        coeff[glob] = _sheet_ratio(cp, k) * sub_coeff
    return coeff


def fold_angles(coefficients: np.ndarray, driver_angles: np.ndarray) -> np.ndarray:
    """Signed fold angles ``(s, e)``, rad, of every edge at main-crease folds ``(s,)``, rad."""
    driver_angles = np.asarray(driver_angles, dtype=float)
    fold = np.tan(driver_angles / 2)[:, None] * coefficients[None, :]
    np.arctan(fold, out=fold)  # in place: one (s, e) array, the same values
    fold *= 2
    return fold


def fold_structure(cp: CreasePattern, driver_angles: np.ndarray) -> FoldedStates:
    """Folded states of a pattern of one or more glued sheets, one shared DOF.

    Every sheet folds in closed form with its driver crease at the main crease's fold (up to
    sign); sheet 0 keeps its designed place, and every other sheet is placed by the rigid
    motion that best puts its glued vertices onto their partners. What is left between
    glued vertices is the glue gap: 0 when the sheets really share one DOF.

    Args:
        cp: the pattern.
        driver_angles: ``(s,) float, rad``: signed fold angles of the main crease.
    """
    driver_angles = np.asarray(driver_angles, dtype=float)
    if cp.n_sheets == 1:
        return fold_motion(cp, driver_angles)
    s = len(driver_angles)
    verts = np.zeros((s, cp.n_vertices, 3))
    fold = np.zeros((s, len(cp.edges)))
    closure = np.zeros(s)
    partner = {}
    for a, b in cp.glue:
        partner.setdefault(int(a), []).append(int(b))
        partner.setdefault(int(b), []).append(int(a))
    key = {(int(a), int(b)): e for e, (a, b) in enumerate(cp.edges)}
    placed = np.zeros(cp.n_vertices, dtype=bool)
    sheet_of = np.full(cp.n_vertices, -1)
    for k in range(cp.n_sheets):
        sheet_of[sorted_unique(cp.faces[cp.face_sheet == k])] = k
    order = _glue_order(cp, sheet_of)
    for k in order:
        sub, ids = sheet_pattern(cp, k)
        ratio = _sheet_ratio(cp, k)
        angles = 2 * np.arctan(ratio * np.tan(driver_angles / 2))
        folded = fold_motion(sub, angles)
        local = folded.motion.vertices
        if k != order[0]:
            mine = [i for i, v in enumerate(ids) if any(placed[p] for p in partner.get(v, []))]
            theirs = [next(p for p in partner[ids[i]] if placed[p]) for i in mine]
            for t in range(s):
                rot, tr = rigid_fit(local[t, mine], verts[t, theirs])
                local[t] = local[t] @ rot.T + tr
        verts[:, ids] = local
        placed[ids] = True
        glob = [key[tuple(sorted((int(ids[a]), int(ids[b]))))] for a, b in sub.edges]
        fold[:, glob] = folded.motion.fold_angle
        closure = np.maximum(closure, folded.closure_error)
    gap = (
        np.linalg.norm(verts[:, cp.glue[:, 0]] - verts[:, cp.glue[:, 1]], axis=-1).max(axis=1)
        if len(cp.glue)
        else np.zeros(s)
    )
    return FoldedStates(Motion(driver_angles, verts, fold), closure, gap)


def motion_solver(
    cp: CreasePattern, coefficients: np.ndarray | None = None
) -> Callable[[np.ndarray], Motion]:
    """``angles (s,) rad -> Motion``: the motion at driver folds given as magnitudes.

    For one sheet the fold coefficients and the topology are worked out once, so that many
    small calls (a bisection) cost only the placement; the numbers are those of
    :func:`fold_structure`, which glued sheets go through.

    Args:
        coefficients: ``(e,)``: :func:`structure_coefficients` of ``cp``, if the caller has
            them (one sheet only; not worked out again).
    """
    sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
    if cp.n_sheets != 1:
        return lambda at: fold_structure(cp, sign * np.asarray(at)).motion
    topo = topology(cp.faces, cp.n_vertices)
    coeff = structure_coefficients(cp) if coefficients is None else np.asarray(coefficients)

    def solve(at: np.ndarray) -> Motion:
        driver = sign * np.asarray(at, dtype=float)
        fold = fold_angles(coeff, driver)
        return Motion(driver_angle=driver, vertices=assemble(cp, topo, fold)[0], fold_angle=fold)

    return solve


def _glue_order(cp: CreasePattern, sheet_of: np.ndarray) -> list[int]:
    """Sheets in breadth-first order over the glue, from sheet 0."""
    links: dict[int, set[int]] = {}
    for a, b in cp.glue:
        sa, sb = int(sheet_of[a]), int(sheet_of[b])
        links.setdefault(sa, set()).add(sb)
        links.setdefault(sb, set()).add(sa)
    order, queue, seen = [], deque([0]), {0}
    while queue:
        k = queue.popleft()
        order.append(k)
        for j in sorted(links.get(k, ())):
            if j not in seen:
                seen.add(j)
                queue.append(j)
    if len(order) != cp.n_sheets:
        raise KinematicsError("some sheets are not glued to the others: no single DOF")
    return order
