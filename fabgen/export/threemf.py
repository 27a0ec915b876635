"""3MF files of the panels: the flat print plate and the designed state, named and coloured.

A 3MF file (3MF core specification 1.3) is a zip of three parts: ``[Content_Types].xml``,
``_rels/.rels`` and ``3D/3dmodel.model``, an XML model whose ``unit="millimeter"`` makes the
coordinates mm. Each object is a mesh (vertices, triangles) with a name and a base material
of a ``<basematerials>`` group, one material per sheet in :data:`fabgen.palette.PALETTE`
(the colours of every output); every object is one ``<item>`` of the build.

A 3MF file has one build, and a slicer puts every object of it on its plate: PrusaSlicer
(2.5, ``--ensure-on-bed`` on by default) moves each object to the bed on its own, so the
designed state (panels at every height and tilt) cannot be printed and would not even keep
its shape there (tests/test_threemf.py reads back what ``prusa-slicer --export-3mf`` makes of
the folded file: every item translated to put its own lowest point at z = 0). Two files:

* ``<name>.3mf``, the plate: the panels laid out as ``<name>_flat.stl`` has them
  (:func:`fabgen.export.stl.print_pose`, spread apart by the print gap), one object per
  panel; with ``hinge: flexure`` one object per printed body (the panels of a sheet and their
  strips, unioned by manifold3d), as it prints.
* ``<name>_folded.3mf``, to look at: the panels in the designed state in the input curve's
  coordinates, one object per panel.

The files are written by hand (zipfile and XML) rather than with lib3mf so that the bytes are
fixed: parts in a fixed order, zip time stamps fixed, coordinates printed with 6 decimals
(nm). Corners that print alike are one vertex and triangles left with fewer than three
vertices are dropped (a panel tapered to a knife edge), so every object is a closed mesh
whose triangles share vertices, as the core specification asks. The tests read the files
back with lib3mf and slice the plate with PrusaSlicer."""

from __future__ import annotations

import re
import zipfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import chain
from os import PathLike
from pathlib import Path
from threading import Event
from xml.sax.saxutils import quoteattr

import numpy as np

from fabgen.atomic import open_output
from fabgen.export import digits
from fabgen.export.stl import (
    PRINT_GAP,
    flat_manifold,
    hex_triangles,
    manifold_arrays,
    print_pose,
)
from fabgen.export.templated import format_pieces
from fabgen.fabrication.layout.spread import spread_apart
from fabgen.fabrication.threads import run_parts

__all__ = [
    "CONTENT_TYPES",
    "MODEL_PATH",
    "RELS",
    "Mesh3mf",
    "Meshes3mf",
    "model_parts",
    "model_xml",
    "threemf_files",
    "weld",
    "write_3mf",
]

#: The model part inside the zip.
MODEL_PATH = "3D/3dmodel.model"

CONTENT_TYPES = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
    '<Default Extension="rels" '
    'ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
    '<Default Extension="model" '
    'ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>'
    "</Types>\n"
)

RELS = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
    f'<Relationship Target="/{MODEL_PATH}" Id="rel0" '
    'Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>'
    "</Relationships>\n"
)

_CORE = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"

#: One object: ``(name, vertices (n, 3) float mm, triangles (m, 3) int, material index)``.
Mesh3mf = tuple[str, np.ndarray, np.ndarray, int]


@dataclass(frozen=True)
class Meshes3mf:
    """Objects back to back: one array for all vertices and one for all triangles.

    Attributes:
        names: ``o`` object names.
        material: ``(o,) int``: each object's base material.
        vertices: ``(n, 3) float, mm``; ``vertex_object (n,) int`` (nondecreasing): whose.
        triangles: ``(m, 3) int`` into ``vertices``; ``triangle_object (m,) int``: whose.
    """

    names: Sequence[str]
    material: np.ndarray
    vertices: np.ndarray
    vertex_object: np.ndarray
    triangles: np.ndarray
    triangle_object: np.ndarray

    @classmethod
    def of(cls, objects: Sequence[Mesh3mf]) -> Meshes3mf:
        """The objects of a list, in its order."""
        nv = np.array([len(v) for _, v, _, _ in objects], dtype=np.int64)
        nt = np.array([len(t) for _, _, t, _ in objects], dtype=np.int64)
        first = np.cumsum(nv) - nv
        return cls(
            [name for name, _, _, _ in objects],
            np.array([int(m) for *_, m in objects], dtype=np.int64),
            np.concatenate([np.asarray(v, float).reshape(-1, 3) for _, v, _, _ in objects]),
            np.repeat(np.arange(len(objects)), nv),
            np.concatenate(
                [
                    np.asarray(t, np.int64).reshape(-1, 3) + a
                    for (_, _, t, _), a in zip(objects, first, strict=True)
                ]
            ),
            np.repeat(np.arange(len(objects)), nt),
        )


def weld(
    meshes: Meshes3mf, before: bytes = b"", after: bytes = b""
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vertices as printed in the file (6 decimals), equal ones merged, in a canonical order.

    The bytes do not depend on the order a mesh library produced: in each object, the
    distinct vertices are sorted by their text, each triangle starts at its lowest vertex
    (keeping its winding) and the triangles are sorted; triangles whose corners merged
    (collapsed ones) are dropped. All objects at once: one sort of every vertex by keys
    that order as its text does (:func:`fabgen.export.digits.fixed6_keys`; the same order
    per object as each object's own), one of every triangle.

    Args:
        meshes: the objects.
        before, after: bytes around each vertex row's text.

    Returns:
        The distinct vertex rows (``'x="..." y="..." z="..."'`` between ``before`` and
        ``after``, ``(k, w) uint8`` text
        NUL-padded, :mod:`fabgen.export.digits`) object by object, the triangles ``(t, 3)
        int`` on them (indices within their object's rows), and the rows and triangles per
        object, ``(o,) int`` each.
    """
    v = np.asarray(meshes.vertices, dtype=float).reshape(-1, 3)
    # np.round(v, 6)'s own steps: the millionths that "%.6f" prints of the rounded value
    micro = np.rint(v * 1e6)
    if len(v) and np.abs(micro).max() >= 4e15:  # beyond 4e9 mm: not printed so
        raise ValueError("3MF coordinates must be below 4e9 mm")
    micro = micro.astype(np.int64)  # (a negative zero is 0: no "-0.000000")
    # sorted by their text (ASCII, as Python sorts the strings): no number's text is the
    # start of another's (six decimals each), so the rows sort as their (x, y, z) texts do
    keys = [digits.fixed6_keys(micro[:, k]) for k in range(3)]
    order = np.lexsort(_paired(keys)[::-1])  # (stable: the first of equal rows first)
    new = np.ones(len(v), dtype=bool)
    for key in keys:
        ranked = key[order]
        new[1:] &= ranked[1:] == ranked[:-1]
    new[1:] = ~new[1:]  # a row unlike the one before it in text order
    rank = np.empty(len(v), dtype=np.int64)
    rank[order] = np.cumsum(new) - 1
    one = order[new]  # the first row of each distinct text
    del keys, order, new
    owner = np.asarray(meshes.vertex_object, dtype=np.int64)
    key = owner * len(one) + rank.reshape(-1)  # object first, then the text's order
    distinct, new = np.unique(key, return_inverse=True)
    n_obj = len(meshes.names)
    row_object = distinct // len(one)
    row_count = np.bincount(row_object, minlength=n_obj)
    local = new.reshape(-1) - (np.cumsum(row_count) - row_count)[owner]
    del key, new, owner
    # indices within an object: int32 (the triangle arrays are the bulk of the temporaries)
    tri = local.astype(np.int32)[np.asarray(meshes.triangles, dtype=np.int64)]
    tri_obj = np.asarray(meshes.triangle_object, dtype=np.int64)
    keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])
    tri, tri_obj = tri[keep], tri_obj[keep]
    a, b, c = tri.T  # (distinct corners) each triangle from its lowest, winding kept
    first_b, first_c = (b < a) & (b < c), (c < a) & (c < b)
    tri = np.where(
        first_b[:, None], tri[:, [1, 2, 0]], np.where(first_c[:, None], tri[:, [2, 0, 1]], tri)
    )
    span = int(tri.max(initial=0)) + 1
    if len(meshes.names) * span**3 < _KEY_LIMIT:  # the sort of (object, v1, v2, v3) as one key
        key = ((tri_obj * span + tri[:, 0]) * span + tri[:, 1]) * span + tri[:, 2]
        order = np.argsort(key, kind="stable")
    else:
        order = np.lexsort((tri[:, 2], tri[:, 1], tri[:, 0], tri_obj))
    tri_count = np.bincount(tri_obj, minlength=n_obj)
    pick = one[distinct % len(one)]
    # (the picked rows hold every distinct value: the fields as wide as for all rows)
    text = digits.fixed6_rows(micro[pick], [before + b'x="', b'" y="', b'" z="', b'"' + after])
    return text, tri[order], row_count, tri_count


def _paired(keys: list[np.ndarray]) -> list[np.ndarray]:
    """Sort keys (most significant first) with the first two made one where their int64
    values fit (one pass of the sort fewer), else as they are."""
    a, b = keys[0], keys[1]
    if a.dtype.kind != "i" or b.dtype.kind != "i" or not len(a):
        return keys
    lo, span = int(b.min()), int(b.max()) - int(b.min()) + 1
    if (int(a.max()) + 1) * span >= 2**62 or int(a.min()) < 0:
        return keys
    return [a * span + (b - lo), *keys[2:]]


#: Above this many (object, v1, v2, v3) combinations the triangles are sorted by lexsort.
_KEY_LIMIT = 2**62

#: The model's records around their numbers.
_OBJECT = '<object id="%d" type="model" name=%s pid="1" pindex="%d">\n<mesh>\n<vertices>\n'
_MIDDLE = b"</vertices>\n<triangles>\n"
_END = b"</triangles>\n</mesh>\n</object>\n"
_ITEM = '<item objectid="%d"/>\n'

#: Objects per string of :func:`model_parts`.
_CHUNK = 2048


#: Characters :func:`xml.sax.saxutils.quoteattr` changes or that change its quotes.
_SPECIAL = re.compile("[&<>\"'\n\r\t]")


def _quoted(names: Sequence[str]) -> np.ndarray:
    """``(o,) object``: the names as XML attribute values (as ``quoteattr`` prints them)."""
    if _SPECIAL.search("".join(names)):
        return np.array([quoteattr(n) for n in names], dtype=object)
    return np.array([f'"{n}"' for n in names], dtype=object)


def model_parts(meshes: Meshes3mf, colors: np.ndarray) -> Iterator[bytes]:
    """The ``3D/3dmodel.model`` XML (UTF-8) of meshes, each an object and a build item, as
    consecutive byte strings: the vertex and triangle records printed as byte arrays
    (:mod:`fabgen.export.digits`), joined with each object's head; welded, printed and
    joined a few thousand objects (:data:`_CHUNK`) at a time, as they are asked for.

    Args:
        meshes: the objects with their names and material indices into ``colors``.
        colors: ``(k, 3) float`` RGB in ``[0, 1]``: the base materials (``sheet_<i>``).
    """
    rgb = np.clip(np.round(np.asarray(colors, dtype=float) * 255), 0, 255).astype(int)
    head = "".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>\n',
            f'<model unit="millimeter" xml:lang="en-US" xmlns="{_CORE}">\n<resources>\n',
            '<basematerials id="1">\n',
            *(
                f'<base name="sheet_{i}" displaycolor="#{r:02X}{g:02X}{b:02X}FF"/>\n'
                for i, (r, g, b) in enumerate(rgb.tolist())
            ),
            "</basematerials>\n",
        ]
    )
    n_obj = len(meshes.names)
    ids = np.arange(2, n_obj + 2)
    objects = np.column_stack(
        [
            ids.astype(object),
            _quoted(meshes.names),
            np.asarray(meshes.material, dtype=np.int64).astype(object),
        ]
    )
    heads = (
        "".join(format_pieces([_OBJECT + "\0"], np.zeros(n_obj, np.int64), [objects]))
        .encode("utf-8")
        .split(b"\0")
    )
    items = format_pieces([_ITEM], np.zeros(n_obj, dtype=np.int64), [ids[:, None]])
    return chain(
        [head.encode("utf-8")],
        (
            text
            for a in range(0, n_obj, _CHUNK)
            for text in _objects_text(_some(meshes, a, a + _CHUNK), heads[a : a + _CHUNK])
        ),
        [b"</resources>\n<build>\n", *(t.encode("utf-8") for t in items)],
        [b"</build>\n</model>\n"],
    )


def _some(meshes: Meshes3mf, a: int, b: int) -> Meshes3mf:
    """Objects ``a`` to ``b`` (exclusive) of meshes, numbered from 0."""
    n = len(meshes.names)
    if a == 0 and b >= n:
        return meshes
    owner = np.asarray(meshes.vertex_object)
    v0, v1 = np.searchsorted(owner, [a, b]).tolist()  # (owners nondecreasing)
    tri_owner = np.asarray(meshes.triangle_object)
    if np.all(tri_owner[1:] >= tri_owner[:-1]):
        t0, t1 = np.searchsorted(tri_owner, [a, b]).tolist()
        pick: slice | np.ndarray = slice(t0, t1)
    else:  # (weld's triangle order does not depend on the order they come in)
        pick = np.flatnonzero((tri_owner >= a) & (tri_owner < b))
    return Meshes3mf(
        meshes.names[a:b],
        np.asarray(meshes.material)[a:b],
        np.asarray(meshes.vertices)[v0:v1],
        owner[v0:v1] - a,
        np.asarray(meshes.triangles)[pick] - v0,
        tri_owner[pick] - a,
    )


def _objects_text(meshes: Meshes3mf, heads: Sequence[bytes]) -> Iterator[bytes]:
    """The objects' XML (:func:`_bodies`), the objects welded on their own: each object's
    records are its own (the fields' NUL padding, which depends on all of them, is
    dropped), so a few thousand at a time give the bytes of all at once."""
    rows, tri, row_count, tri_count = weld(meshes, b"<vertex ", b"/>\n")
    vertex_text, vertex_len = digits.packed(rows)
    del rows
    table = digits.naturals(int(tri.max(initial=0)) + 1)  # the indices' text, gathered
    tri_text, tri_len = digits.packed(
        digits.rows(
            b'<triangle v1="',
            table[tri[:, 0]],
            b'" v2="',
            table[tri[:, 1]],
            b'" v3="',
            table[tri[:, 2]],
            b'"/>\n',
        )
    )
    return _bodies(heads, vertex_text, vertex_len, row_count, tri_text, tri_len, tri_count)


def _bodies(heads, vertex_text, vertex_len, row_count, tri_text, tri_len, tri_count):
    """The objects' XML, :data:`_CHUNK` objects per byte string: each its head, vertex
    records, the middle, triangle records, end (records back to back in ``*_text``, their
    lengths ``*_len``, per object ``row_count`` and ``tri_count`` of them)."""
    spans = []  # per object: its vertex records' bytes from, to; its triangle records'
    for length, count in ((vertex_len, row_count), (tri_len, tri_count)):
        at = np.concatenate([[0], np.cumsum(length)])
        first = np.cumsum(count) - count
        spans += [at[first].tolist(), at[first + count].tolist()]
    vertex_view, tri_view = memoryview(vertex_text), memoryview(tri_text)
    n = len(spans[0])
    for a in range(0, n, _CHUNK):
        b = min(a + _CHUNK, n)
        pieces: list = [_MIDDLE] * (5 * (b - a))  # per object its five pieces, in place
        pieces[0::5] = heads[a:b]
        for k, view in ((1, vertex_view), (3, tri_view)):  # slices made in C (map)
            pieces[k::5] = map(view.__getitem__, map(slice, spans[k - 1][a:b], spans[k][a:b]))
        pieces[4::5] = [_END] * (b - a)
        yield b"".join(pieces)


def model_xml(meshes: Meshes3mf, colors: np.ndarray) -> str:
    """The ``3D/3dmodel.model`` XML of meshes (:func:`model_parts` joined)."""
    return b"".join(model_parts(meshes, colors)).decode("utf-8")


def write_3mf(
    path: str | PathLike[str],
    objects: Meshes3mf | Sequence[Mesh3mf],
    colors: np.ndarray,
    stop: Event | None = None,
) -> Path:
    """Write a 3MF file of meshes, byte-for-byte reproducible (see :func:`model_parts`):
    each part one deflate stream (level 6), the model fed to it a string at a time.

    ``stop`` (optional): once it is set, the file is left unfinished (the caller is
    failing: another file's thread raised or it was interrupted)."""
    if not isinstance(objects, Meshes3mf):
        objects = Meshes3mf.of(objects)
    path = Path(path)
    parts = [
        ("[Content_Types].xml", [CONTENT_TYPES.encode("utf-8")]),
        ("_rels/.rels", [RELS.encode("utf-8")]),
        (MODEL_PATH, model_parts(objects, colors)),
    ]
    with open_output(path) as raw, zipfile.ZipFile(raw, "w") as zf:
        for arcname, texts in parts:
            info = zipfile.ZipInfo(arcname, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            # level 6, as writestr(..., compresslevel=6) sets it (compress_level from 3.13)
            level = "compress_level" if hasattr(info, "compress_level") else "_compresslevel"
            setattr(info, level, 6)
            with zf.open(info, "w") as part:
                for text in texts:
                    if stop is not None and stop.is_set():
                        return path
                    part.write(text)
    return path


def threemf_files(
    directory: str | PathLike[str],
    name: str,
    flat: np.ndarray,
    designed: np.ndarray,
    names: Sequence[str],
    face_sheet: np.ndarray,
    colors: np.ndarray,
    strips: np.ndarray | None = None,
    strip_faces: np.ndarray | None = None,
    print_gap: float = PRINT_GAP,
) -> list[Path]:
    """Write ``<name>.3mf`` (the print plate) and ``<name>_folded.3mf`` (designed state).

    Args:
        directory: an existing folder.
        name: the file stem.
        flat: ``(f, 8, 3) float, mm``: the panels as made, in the crease pattern.
        designed: ``(f, 8, 3) float, mm``: the same panels in the designed state.
        names: ``f`` object names (:func:`fabgen.fabrication.solids.panel_names`).
        face_sheet: ``(f,) int``: each panel's sheet, the index of its material.
        colors: ``(k, 3) float`` RGB: one material per sheet, ``k > face_sheet.max()``.
        strips: ``(h, 8, 3) float, mm`` flexure strips (crease pattern), or None.
        strip_faces: ``(h, 2) int``: the two panels each strip joins (with ``strips``).
        print_gap: mm, without strips: as :func:`fabgen.export.stl.stl_files`.

    Returns:
        The two paths, plate first.
    """
    directory = Path(directory)
    out = [directory / f"{name}.3mf", directory / f"{name}_folded.3mf"]
    sheet = np.asarray(face_sheet, dtype=int)
    flat = np.asarray(flat, dtype=float)
    has_strips = strips is not None and len(strips) > 0

    def plate() -> Meshes3mf | list[Mesh3mf]:
        if has_strips:
            assert strips is not None and strip_faces is not None
            return _flexure_bodies(flat, np.asarray(strips, float), np.asarray(strip_faces), sheet)
        shifted = flat
        if print_gap > 0:  # the layout of <name>_flat.stl (stl_files)
            shift = spread_apart(flat[:, :4, :2], print_gap * (1 + 1e-3))
            shifted = flat + np.concatenate([shift, np.zeros((len(flat), 1))], axis=1)[:, None]
        return _panel_meshes(print_pose(shifted), names, sheet)

    def designed_state() -> Meshes3mf:
        return _panel_meshes(np.asarray(designed, float), names, sheet)

    def work(k: int, stop: Event) -> Path:
        # meshes made in the file's own thread (not held while the other file is made)
        return write_3mf(out[k], (plate, designed_state)[k](), colors, stop)

    # the two files side by side: deflate (most of the time) runs without the GIL
    return run_parts(work, [0, 1])


def _panel_meshes(vertices: np.ndarray, names: Sequence[str], sheet: np.ndarray) -> Meshes3mf:
    """One mesh per hexahedron ``(f, 8, 3)``, its own closed shell."""
    v, tri = hex_triangles(vertices)  # triangles of each hexahedron on its own 8 corners
    f = len(vertices)
    return Meshes3mf(names, np.asarray(sheet), v, np.repeat(np.arange(f), 8), tri, tri[:, 0] // 8)


def _flexure_bodies(
    flat: np.ndarray, strips: np.ndarray, strip_faces: np.ndarray, sheet: np.ndarray
) -> list[Mesh3mf]:
    """The printed bodies of a flexure layout: the panels joined by strips, each group's
    union (print pose), named ``sheet_<s>`` after its sheet, in the order of first panels."""
    parent = list(range(len(flat)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in np.asarray(strip_faces, dtype=int).tolist():
        ra, rb = root(a), root(b)
        parent[max(ra, rb)] = min(ra, rb)
    group = np.array([root(i) for i in range(len(flat))])
    strip_group = group[np.asarray(strip_faces, dtype=int)[:, 0]]
    placed = print_pose(np.concatenate([flat, strips]))
    panels, lifted = placed[: len(flat)], placed[len(flat) :]
    bodies: list[Mesh3mf] = []
    taken: dict[str, int] = {}
    for g in np.unique(group).tolist():  # roots are each group's lowest panel: sorted
        s = int(sheet[g])
        label = f"sheet_{s}"
        taken[label] = taken.get(label, 0) + 1
        if taken[label] > 1:  # a sheet in pieces (not made by fabgen's patterns)
            label = f"{label}_{taken[label]}"
        body = flat_manifold(panels[group == g], lifted[strip_group == g])
        bodies.append((label, *manifold_arrays(body), s))
    return bodies
