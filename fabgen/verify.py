"""Every figure of the report, recomputed from a written FOLD document.

The checks read only what a user's tool would read (the FOLD arrays), so a figure in
``report.json`` can never describe geometry other than the file's.
"""

from __future__ import annotations

import gc
import json
from typing import Any

import numpy as np

from fabgen.geometry.checks import (
    angle_defects,
    degree4_residuals,
    isometry_errors,
    kawasaki_errors,
    planarity_errors,
)
from fabgen.geometry.folds import signed_fold_angles
from fabgen.geometry.mesh import topology
from fabgen.kinematics.degree4 import vertex_stars
from fabgen.kinematics.dof import glued_mesh, numerical_dof

__all__ = ["TOLERANCES", "fold_figures", "read_fold_text", "tolerance_warnings"]

#: Largest value of each figure that counts as round-off (relative figures are ratios, the
#: ``_mm`` ones are scaled by the model's size, angles are in degrees).
TOLERANCES = {
    "max_kawasaki_error_deg": 1e-9,
    "max_angle_defect_deg": 1e-9,
    "max_isometry_error": 1e-9,
    "max_planarity_error_mm": 1e-9,
    "max_closure_error_mm": 1e-9,
    "max_degree4_error": 1e-9,
    "max_crease_angle_error_deg": 1e-9,
    "max_fold_angle_mismatch_deg": 1e-9,
    "max_glue_gap_mm": 1e-9,
}


def read_fold_text(text: str) -> dict[str, Any]:
    """``json.loads`` of a FOLD text, with the cyclic garbage collector paused meanwhile.

    The millions of new lists of a large FOLD file are no cycles, but each collection the
    collector starts while they are made scans all of them: about half the time of the read.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        return json.loads(text)
    finally:
        if enabled:
            gc.enable()


def _max(a: np.ndarray) -> float:
    return float(np.max(np.abs(a))) if a.size else 0.0


def fold_figures(doc: dict[str, Any], fold_angle_deg: float) -> dict[str, Any]:
    """Checks of a FOLD document written by fabgen.

    Args:
        doc: the document, as read back with ``json``.
        fold_angle_deg: the configured crease fold angle of the designed state.

    Returns:
        ``panels``, ``vertices``, ``dof``, ``motion_range_deg``, and the ``max_*`` figures of
        :data:`TOLERANCES`, except the closure error, which is the kinematics' own.
    """
    v2 = np.asarray(doc["vertices_coords"], dtype=float)
    faces = np.asarray(doc["faces_vertices"], dtype=int)
    topo = topology(faces, len(v2))
    if not np.array_equal(topo.edges, np.asarray(doc["edges_vertices"])):
        raise ValueError("edges_vertices do not match the faces")
    frames = doc["file_frames"]
    states = np.array([f["vertices_coords"] for f in frames], dtype=float)
    written = np.radians(np.array([f["edges_foldAngle"] for f in frames], dtype=float))
    measured = signed_fold_angles(states, faces, topo)
    stars = vertex_stars(v2, topo)
    crease_edges = np.concatenate(
        [_path_edges(topo.edges, np.asarray(c)) for c in doc["fabgen:curve_vertices"]]
    )
    crease_edges = crease_edges[topo.interior_edge[crease_edges]]
    crease_deg = np.degrees(np.abs(measured[:, crease_edges]))
    designed_off = np.abs(crease_deg[0] - fold_angle_deg)
    spread = crease_deg[1:].max(axis=1) - crease_deg[1:].min(axis=1)
    glue = np.asarray(doc.get("fabgen:glue", []), dtype=int).reshape(-1, 2)
    dof = numerical_dof(*glued_mesh(states[0], faces, glue))
    motion_deg = [f["fabgen:fold_angle"] for f in frames[1:]]
    sheets = np.asarray(doc.get("fabgen:face_sheet", np.zeros(len(faces))), dtype=int)
    glued = {}
    if len(glue):
        gap = np.linalg.norm(states[:, glue[:, 0]] - states[:, glue[:, 1]], axis=-1)
        glued["max_glue_gap_mm"] = float(gap.max())
    return {
        "panels": int(len(faces)),
        "vertices": int(len(v2)),
        "sheets": int(sheets.max()) + 1,
        **glued,
        "dof": dof.dof,
        "dof_smallest_singular_value": dof.smallest_kept,
        "fold_angle_deg": float(crease_deg[0].mean()),
        "motion_range_deg": [float(min(motion_deg)), float(max(motion_deg))],
        "max_kawasaki_error_deg": float(np.degrees(_max(kawasaki_errors(stars.sectors)))),
        "max_angle_defect_deg": float(np.degrees(_max(angle_defects(states, faces, topo)))),
        "max_isometry_error": _max(isometry_errors(states, v2, faces)),
        "max_planarity_error_mm": _max(planarity_errors(states, faces)),
        "max_degree4_error": _max(degree4_residuals(measured, stars.edges, stars.sectors)),
        "max_crease_angle_error_deg": float(max(_max(designed_off), _max(spread))),
        "max_fold_angle_mismatch_deg": float(np.degrees(_max(measured - written))),
    }


def _path_edges(edges: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Edge ids along a vertex path."""
    key = {(int(a), int(b)): i for i, (a, b) in enumerate(edges)}
    return np.array(
        [key[tuple(sorted((int(a), int(b))))] for a, b in zip(path[:-1], path[1:], strict=True)]
    )


def tolerance_warnings(figures: dict[str, Any], size_mm: float) -> list[str]:
    """Warnings for every figure above its tolerance (``_mm`` figures scale with ``size_mm``)."""
    out = []
    for key, tol in TOLERANCES.items():
        limit = tol * size_mm if key.endswith("_mm") else tol
        if key in figures and not figures[key] <= limit:
            out.append(f"{key} = {figures[key]:.3g} exceeds its tolerance {limit:.3g}")
    if figures.get("dof", 1) != 1:
        out.append(f"the numerical DOF is {figures['dof']}, not 1")
    return out
