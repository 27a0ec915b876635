"""Vertices merged across glue pairs: one id per point of the folded structure.

Sheets glued along a line share its points; a glue pair ``(a, b)`` says vertices ``a`` and
``b`` are one point. Pairs chain (``a-b``, ``b-c`` make one point of three), so the merge is
the connected components of the glue graph, whatever the order of the pairs. Numpy, with
``scipy.sparse.csgraph`` loaded when there is glue to merge.

The glue wedges of docs/geometry.md §8.3 are measured on the merged vertices.
"""

from __future__ import annotations

import numpy as np

__all__ = ["glued_vertices"]


def glued_vertices(n: int, glue: np.ndarray) -> np.ndarray:
    """``(n,) int``: for every vertex the smallest id of the vertices it is glued to (itself
    included): one id per point of the folded structure.

    Args:
        n: number of vertices.
        glue: ``(k, 2) int`` pairs of vertex ids (any order, chains allowed).
    """
    pairs = np.asarray(glue, dtype=np.intp).reshape(-1, 2)
    if n == 0 or not len(pairs):
        return np.arange(n)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    # the first vertex of each component (ids ascending) is its smallest
    _, first = np.unique(label, return_index=True)
    return first[label]
