"""STL files of the panels: the printable flat layout and the designed folded state.

Meshes come straight from the exact polyhedra (12 triangles per hexahedron, outward), never
through a general tessellator: ``<name>_flat.stl`` is the flat layout laid front-down for
printing (the hinge surface on the bed, lowest z at 0); with ``hinge: flexure`` the panels
and the flexure strips are unioned by manifold3d into one watertight body per sheet, and its
triangles are put in a canonical order. Without strips the panels are separate parts (to be
glued on a membrane, or loose): each is its own closed shell, spread apart from the layout's
middle until every two are more than :data:`PRINT_GAP` apart, so that a slicer keeps them
apart. ``<name>_folded.stl`` is the designed state in the input curve's coordinates, the
panels as made (neighbours apart by the hinge gap, so every shell is closed and no edge is
shared); panels that touch there (glued ones, sharing corners) are written as their union,
one body. Without a union, the hexahedra's own triangles are written panel by panel, an order
fixed by the input. Files are binary STL written with numpy and a fixed header, so the same
input gives the same bytes."""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fabgen.atomic import open_output
from fabgen.fabrication.layout.spread import spread_apart
from fabgen.fabrication.panels import HEX_TRIANGLES
from fabgen.fabrication.threads import run_parts

if TYPE_CHECKING:  # pragma: no cover
    import manifold3d

__all__ = [
    "PRINT_GAP",
    "SLIVER_ULPS",
    "STL_HEADER",
    "flat_manifold",
    "hex_manifold",
    "hex_triangles",
    "manifold3d_union",
    "manifold_arrays",
    "print_pose",
    "shares_corners",
    "stl_files",
    "write_stl",
]

#: mm, the least gap between separate printed parts in a flat print (over two extrusion
#: widths of a 0.4 mm nozzle, so that neither the first layer nor the slicer joins them).
PRINT_GAP = 1.0

#: The 80-byte binary STL header (no time stamp).
STL_HEADER = b"fabgen binary STL, units mm".ljust(80, b" ")

#: Corner pairs ``(18, 2)`` joined by an edge of some triangle of ``HEX_TRIANGLES``.
_HEX_EDGES = np.unique(
    np.sort(
        np.concatenate(
            [HEX_TRIANGLES[:, [0, 1]], HEX_TRIANGLES[:, [1, 2]], HEX_TRIANGLES[:, [2, 0]]]
        ),
        axis=1,
    ),
    axis=0,
)

_STL_DTYPE = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


def print_pose(vertices: np.ndarray) -> np.ndarray:
    """Lay a flat layout front-down for printing.

    A half turn about the x axis (a rotation, not a mirror: ``(x, y, z) -> (x, -y, -z)``)
    puts the hinge surface ``z = 0`` on the bed with the panels above it, then a translation
    moves the lowest corner to ``x = y = z = 0``.

    Args:
        vertices: ``(..., 3) float, mm``: crease-pattern coordinates (hinge surface at z = 0,
            panel backs at negative z).

    Returns:
        ``(..., 3)`` in print coordinates.
    """
    p = np.asarray(vertices, dtype=float) * np.array([1.0, -1.0, -1.0])
    flat = p.reshape(-1, 3)
    if not len(flat):
        return p
    # each coordinate's least along its column (a reduction over the long axis per column
    # is some times faster than one over axis 0 of (n, 3))
    return p - np.array([flat[:, c].min() for c in range(3)])


def hex_manifold(vertices: np.ndarray) -> manifold3d.Manifold:
    """Disjoint hexahedra as one manifold (no boolean: each is its own closed shell).

    Args:
        vertices: ``(n, 8, 3) float, mm``: corners in the layout of ``HEX_TRIANGLES``.

    Raises:
        ValueError: the mesh is not a valid manifold (e.g. a panel turned inside out).
    """
    import manifold3d

    vertices = np.asarray(vertices, dtype=float)
    n = len(vertices)
    tris = (HEX_TRIANGLES[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
    mesh = manifold3d.Mesh64(
        vert_properties=np.ascontiguousarray(vertices.reshape(-1, 3)),
        tri_verts=np.ascontiguousarray(tris, dtype=np.uint64),
    )
    solid = manifold3d.Manifold(mesh)
    if solid.status() != manifold3d.Error.NoError:
        raise ValueError(f"hexahedra do not form a manifold: {solid.status()}")
    return solid


#: Edges of the flexure union shorter than this many float32 steps of the largest coordinate
#: are collapsed before writing (below an STL's own resolution, so the shape is unchanged).
SLIVER_ULPS = 8


def flat_manifold(panels: np.ndarray, strips: np.ndarray | None = None) -> manifold3d.Manifold:
    """The flat layout as one manifold: the panels, unioned with the flexure strips if any.

    Args:
        panels: ``(f, 8, 3) float, mm``, in any coordinates (e.g. :func:`print_pose`).
        strips: ``(h, 8, 3) float, mm``, the same coordinates, or None.

    Returns:
        Without strips, the panels as separate shells (no boolean); with strips, their
        union: one body per connected sheet.
    """

    body = hex_manifold(panels)
    if strips is None or len(strips) == 0:
        return body
    # strips overlap one another inside the panels: each is its own operand
    parts = [body] + [hex_manifold(s[None]) for s in np.asarray(strips, dtype=float)]
    # The union may keep slivers (edges shorter than single precision can tell apart) that
    # an STL, in float32, would weld into edges of four triangles: collapse them first.
    reach = max(float(np.abs(panels).max()), float(np.abs(strips).max()))
    return manifold3d_union(parts, reach)


def manifold_arrays(solid: manifold3d.Manifold) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (n, 3) float64, triangles (m, 3) int64)`` of a manifold."""
    mesh = solid.to_mesh64()
    return (
        np.asarray(mesh.vert_properties, dtype=float)[:, :3],
        np.asarray(mesh.tri_verts, dtype=np.int64),
    )


def write_stl(
    path: str | PathLike[str],
    vertices: np.ndarray,
    triangles: np.ndarray,
    canonical: bool = True,
) -> Path:
    """Write a binary STL, byte-for-byte reproducible.

    With ``canonical``, each triangle starts at its lexicographically smallest corner
    (keeping its winding) and the triangles are sorted by the bytes of their corners (one
    stable sort of the 36-byte rows), so the bytes do not depend on the order a mesh library
    happened to produce; without, the triangles are written as given (for meshes whose order
    is already fixed by their input). The header is :data:`STL_HEADER`.

    Args:
        path: the ``.stl`` file.
        vertices: ``(n, 3) float, mm``.
        triangles: ``(m, 3) int``, counter-clockwise seen from outside.
        canonical: sort as above.

    Returns:
        The path written.
    """
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    m = len(triangles)
    # the whole file as one byte array; the records' 12 floats seen through 50-byte strides
    data = np.zeros(84 + m * _STL_DTYPE.itemsize, dtype=np.uint8)
    data[:80] = np.frombuffer(STL_HEADER, dtype=np.uint8)
    data[80:84] = np.frombuffer(np.uint32(m).astype("<u4").tobytes(), dtype=np.uint8)
    record = np.ndarray((m, 12), "<f4", data, 84, (_STL_DTYPE.itemsize, 4))
    block = np.empty((m, 12), dtype="<f4") if canonical else record
    # coordinate by coordinate, triangles last ((3, 3, t) rows: no short axes to reduce
    # over), a block of triangles at a time (the float64 temporaries stay in the caches);
    # the corners in single precision, gathered from the vertices cast once (the same
    # values as the corners cast), without negative zeros
    v = np.ascontiguousarray(vertices.T)
    v32 = vertices.astype("<f4")
    v32 += np.float32(0.0)
    for a in range(0, m, _STL_BLOCK):
        tri = triangles[a : a + _STL_BLOCK]
        block[a : a + len(tri), :3] = _unit_normals(np.take(v, tri.T, axis=1)).T
        block[a : a + len(tri), 3:] = np.take(v32, tri, axis=0).reshape(len(tri), 9)
    if canonical:
        c32 = block[:, 3:].reshape(m, 3, 3)
        first = _smallest_corner(c32)  # start each triangle there, keeping its winding
        turn = (first[:, None] + np.arange(3)) % 3 + 3 * np.arange(m)[:, None]
        c32 = c32.reshape(-1, 3)[turn]  # (m, 3, 3), contiguous
        rows = c32.reshape(m, 9).view(np.dtype((np.void, 36)))
        order = np.argsort(rows[:, 0], kind="stable")
        record[:, :3], record[:, 3:] = block[order, :3], c32[order].reshape(m, 9)
    path = Path(path)
    with open_output(path) as f:
        f.write(memoryview(data))
    return path


#: Triangles whose normals :func:`write_stl` works out at a time.
_STL_BLOCK = 1 << 14


def _unit_normals(corners: np.ndarray) -> np.ndarray:
    """``(3, m)``: unit normals of triangles ``(3 coordinates, 3 corners, m)`` (zero where
    one collapses), term by term as ``np.cross`` computes them, without its setup."""
    e1 = np.subtract(corners[:, 1], corners[:, 0])
    e2 = np.subtract(corners[:, 2], corners[:, 0])
    normal, scratch = np.empty_like(e1), np.empty_like(e1[0])
    for c, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):  # e1[a] e2[b] - e1[b] e2[a]
        np.multiply(e1[a], e2[b], out=normal[c])
        np.multiply(e1[b], e2[a], out=scratch)
        np.subtract(normal[c], scratch, out=normal[c])
    del e1, e2
    length = np.multiply(normal[0], normal[0])  # (x x + y y) + z z, then the root
    length += np.multiply(normal[1], normal[1], out=scratch)
    length += np.multiply(normal[2], normal[2], out=scratch)
    np.sqrt(length, out=length)
    np.divide(normal, length, out=normal, where=length > 0)
    normal[:, length == 0] = 0.0
    return normal


def _smallest_corner(corners: np.ndarray) -> np.ndarray:
    """``(m,) int``: index of each triangle's lexicographically smallest corner (x, y, z)."""
    best = np.zeros(len(corners), dtype=np.int64)
    for k in (1, 2):
        a, b = corners[np.arange(len(corners)), best], corners[:, k]
        same_x, same_xy = b[:, 0] == a[:, 0], (b[:, 0] == a[:, 0]) & (b[:, 1] == a[:, 1])
        less = (
            (b[:, 0] < a[:, 0]) | (same_x & (b[:, 1] < a[:, 1])) | (same_xy & (b[:, 2] < a[:, 2]))
        )
        best = np.where(less, k, best)
    return best


def stl_files(
    directory: str | PathLike[str],
    name: str,
    flat: np.ndarray,
    designed: np.ndarray,
    strips: np.ndarray | None = None,
    print_gap: float = PRINT_GAP,
) -> list[Path]:
    """Write ``<name>_flat.stl`` (print layout) and ``<name>_folded.stl`` (designed state).

    Args:
        directory: an existing folder.
        name: the file stem.
        flat: ``(f, 8, 3) float, mm``: panels in the crease pattern (``PanelSolids.vertices``,
            as made).
        designed: ``(f, 8, 3) float, mm``: the same panels in the designed state.
        strips: for ``hinge: flexure``, ``FlexureStrips.vertices`` ``(h, 8, 3)``, unioned
            with the panels in the flat file; None for ``membrane`` and ``none`` (panels as
            separate shells). The folded file holds the panels only (a strip bends).
        print_gap: mm, without strips: the panels are spread apart
            (:func:`fabgen.fabrication.layout.spread_apart`) until every two are more than
            this apart; 0 leaves them in place.

    Returns:
        The two paths, flat first.
    """
    directory = Path(directory)
    out = [directory / f"{name}_flat.stl", directory / f"{name}_folded.stl"]
    work = [
        lambda: _write_flat(out[0], np.asarray(flat, dtype=float), strips, print_gap),
        lambda: _write_folded(out[1], np.asarray(designed, dtype=float)),
    ]
    # the two files side by side: their numpy work on whole arrays runs without the GIL
    return run_parts(lambda w, stop: w(), work)


def _write_flat(path: Path, flat: np.ndarray, strips: np.ndarray | None, print_gap: float) -> Path:
    """``<name>_flat.stl`` (:func:`stl_files`)."""
    has_strips = strips is not None and len(strips) > 0
    if not has_strips and print_gap > 0:
        # the footprint is the widest section of a panel: its front (the back is inset);
        # a thousandth more, so that the gap survives the float32 corners of the file
        shift = spread_apart(flat[:, :4, :2], print_gap * (1 + 1e-3))
        flat = flat + np.concatenate([shift, np.zeros((len(flat), 1))], axis=1)[:, None]
    placed = print_pose(np.concatenate([flat, strips]) if has_strips else flat)
    if has_strips:  # the union: manifold3d's triangles, put in canonical order
        return write_stl(
            path, *manifold_arrays(flat_manifold(placed[: len(flat)], placed[len(flat) :]))
        )
    return write_stl(path, *hex_triangles(placed), canonical=False)


def _write_folded(path: Path, designed: np.ndarray) -> Path:
    """``<name>_folded.stl`` (:func:`stl_files`)."""
    if shares_corners(designed):  # panels that touch (glued): one body, as they are built
        parts = [hex_manifold(p[None]) for p in designed]
        union = manifold3d_union(parts, float(np.abs(designed).max()))
        return write_stl(path, *manifold_arrays(union))
    return write_stl(path, *hex_triangles(designed), canonical=False)


def shares_corners(vertices: np.ndarray) -> bool:
    """Whether two hexahedra ``(n, 8, 3)`` share a corner in single precision.

    Separate shells that touch (glued panels along their glue faces) would share corners in
    an STL, and a mesh welded by position would not be 2-manifold there: such panels are
    written as their union instead.
    """
    v32 = np.ascontiguousarray(np.asarray(vertices, dtype="<f4") + np.float32(0.0))
    if len(v32) < 2:
        return False
    bits = v32.reshape(-1, 3).view("<u4").astype(np.uint64)  # equal floats, equal bits
    # one 64-bit key per corner (equal corners, equal keys): only corners whose key comes
    # twice can be shared, usually none, so the exact sort below sees only those
    key = (bits[:, 0] << np.uint64(32)) | bits[:, 1]
    key ^= bits[:, 2] * np.uint64(0x9E3779B97F4A7C15)
    ordered = np.sort(key)
    twice = ordered[1:][ordered[1:] == ordered[:-1]]
    if not len(twice):
        return False
    owner = np.arange(len(bits)) // v32.shape[1]
    pick = np.isin(key, twice)
    return _shared(bits[pick], owner[pick])


def _shared(bits: np.ndarray, owner: np.ndarray) -> bool:
    """Whether two corners ``(c, 3) uint64`` (their float32 bits) of different ``owner``
    ``(c,) int`` are equal."""
    xy, z = (bits[:, 0] << np.uint64(32)) | bits[:, 1], bits[:, 2]
    order = np.lexsort((z, xy))  # equal corners side by side
    xy, z = xy[order], z[order]
    owner = owner[order]
    same = (xy[1:] == xy[:-1]) & (z[1:] == z[:-1])
    # a run of one corner with two owners has two neighbours of different owners
    return bool(np.any(same & (owner[1:] != owner[:-1])))


def manifold3d_union(parts: list, reach: float) -> manifold3d.Manifold:
    """The union of manifolds, with the slivers a float32 STL would weld collapsed
    (edges under :data:`SLIVER_ULPS` float32 steps of ``reach``, the largest coordinate)."""
    import manifold3d

    union = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add)
    return union.simplify(SLIVER_ULPS * float(np.finfo(np.float32).eps) * reach)


def hex_triangles(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Disjoint hexahedra as one mesh, each its own closed shell, in the given order.

    What :func:`hex_manifold` makes without a boolean, straight: the triangles are those of
    ``HEX_TRIANGLES``, hexahedron by hexahedron, so their order depends only on the input.
    Triangles that collapse in single precision (two corners of a knife edge within round-off)
    are left out, as manifold3d would collapse them.

    Args:
        vertices: ``(n, 8, 3) float, mm``.

    Returns:
        ``(vertices (8 n, 3) float64, triangles (m, 3) int64)``, ``m <= 12 n``.

    Raises:
        ValueError: a corner is not finite.
    """
    vertices = np.asarray(vertices, dtype=float)
    if not np.isfinite(vertices).all():
        raise ValueError("hexahedron corners must be finite")
    flat = vertices.reshape(-1, 3)
    tris = (HEX_TRIANGLES[None] + 8 * np.arange(len(vertices))[:, None, None]).reshape(-1, 3)
    v32 = vertices.astype("<f4")
    i, j = _HEX_EDGES.T
    # an edge whose two corners are one point in single precision (coordinate by coordinate:
    # no reduction over an axis of 3)
    same = np.ones((len(vertices), len(i)), dtype=bool)
    for c in range(3):
        coord = np.ascontiguousarray(v32[..., c])
        same &= coord[:, i] == coord[:, j]
    if not same.any():
        return flat, tris
    c32 = flat.astype("<f4")[tris]  # (m, 3, 3)
    same = np.all(c32 == np.roll(c32, 1, axis=1), axis=2).any(axis=1)
    return flat, tris[~same]
