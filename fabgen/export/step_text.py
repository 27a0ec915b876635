"""STEP AP214 text of hexahedra, written directly: an assembly of named, coloured solids.

Every panel (and flexure strip) is a convex hexahedron with planar faces, so its B-rep is
the same handful of entities each time: 8 vertices, 12 straight edges (``LINE``), 6 faces
(``PLANE`` through the face's first corner, with its outward Newell normal), one closed
shell; fewer where corners merge (:func:`fabgen.fabrication.solids.hex_faces`, as
:func:`~fabgen.fabrication.solids.panel_solid` builds them). Each distinct topology is laid
out once as a template of literal text between fields (entity numbers, coordinates, names);
a solid is its template with its own fields, its entities numbered by arithmetic (its first
entity number plus a fixed offset). A chunk of solids of one template is one ``uint8`` array,
a row per solid (:class:`~fabgen.export.templated.ByteRecord`): each kind of field is copied
in at once (the numbers gathered from a table of their digits, the coordinates printed by
one call), every field as wide as its longest text in the chunk, and the NULs that pad the
shorter ones are dropped: no Python loop per solid, no CAD kernel. Chunks are cut where the
entity numbers gain a digit, so that they pad nothing. Coordinates are Python's shortest
round-trip ``repr``, so the file holds the corners exactly (the volumes read back agree with
:func:`~fabgen.fabrication.solids.hex_volumes` to round-off).

The file: one assembly product (the file's name) with one component per solid, each a
product named ``names[i]`` whose ``ADVANCED_BREP_SHAPE_REPRESENTATION`` holds a
``MANIFOLD_SOLID_BREP``, placed without a transformation; one surface colour
(``COLOUR_RGB``) style per distinct colour, one ``STYLED_ITEM`` per solid; units mm; the
length uncertainty is the largest B-rep tolerance the solids need. Shared things (contexts,
the identity placement, the styles) are written once, so the file is about 30 % smaller
than OCCT's for the same solids. The bytes depend only on the input (the header's time
stamp is fixed).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from os import PathLike
from pathlib import Path

import numpy as np

from fabgen.atomic import open_output
from fabgen.export import digits
from fabgen.export.templated import ByteRecord, text_of
from fabgen.fabrication.solids import HEX_QUADS, hex_faces

__all__ = ["STEP_TIMESTAMP", "write_hexahedra_step"]

#: The FILE_NAME time stamp written to every STEP file (fixed for reproducible bytes).
STEP_TIMESTAMP = "2000-01-01T00:00:00"

#: Solids rendered at a time at most (bounds the memory of a chunk's rows).
_CHUNK = 1024

# entity numbers of the shared entities at the top of every file (see _head)
_PRODUCT_CONTEXT, _PD_CONTEXT, _CONTEXT, _ORIGIN, _IDENTITY = 3, 4, 9, 13, 14
_ROOT_PD, _ROOT_SR, _N_HEAD = 17, 19, 20
_STYLE_LENGTH = 7  # entities per colour style; the last is its PRESENTATION_STYLE_ASSIGNMENT

_EXPONENT = re.compile(r"(?m)^(-?\d+)e")


class _Template:
    """One solid's entities as literal text between fields, numbered from 0 (its base).

    A field is ``(kind, arg)``: ``"i"`` the solid's own entity ``arg`` (base + arg), ``"f"``
    its ``arg``-th triple of coordinates (``x,y,z``), ``"n"`` its name, ``"k"`` its usage
    number, ``"c"`` its colour style.
    """

    def __init__(self) -> None:
        self.text = [""]
        self.kind: list[str] = []
        self.arg: list[int] = []
        self.count = 0  # entities
        self.floats = 0  # coordinate triples
        self.product = self.solid = 0  # the PRODUCT and the MANIFOLD_SOLID_BREP
        self.topology: tuple[list, list, list] = ([], [], [])  # as from _topology

    def new(self) -> int:
        self.count += 1
        return self.count - 1

    def put(self, *parts: str | tuple[str, int]) -> None:
        for part in parts:
            if isinstance(part, str):
                self.text[-1] += part
            else:
                self.kind.append(part[0])
                self.arg.append(part[1])
                self.text.append("")

    def ref(self, ident: int) -> tuple[str, tuple[str, int]]:
        return "#", ("i", ident)

    def refs(self, idents: Sequence[int]) -> list[str | tuple[str, int]]:
        out: list[str | tuple[str, int]] = ["("]
        for k, ident in enumerate(idents):
            out += [("," if k else "") + "#", ("i", ident)]
        return [*out, ")"]

    def xyz(self) -> list[str | tuple[str, int]]:
        self.floats += 1
        return ["(", ("f", self.floats - 1), ")"]

    def entity(self, *body: str | tuple[str, int]) -> int:
        ident = self.new()
        self.put("#", ("i", ident), "=", *body, ";\n")
        return ident


def _topology(rep: Sequence[int], kept: Sequence[bool]) -> tuple[list, list, list]:
    """Corners, edges and faces of a hexahedron whose corners merge as ``rep``.

    Args:
        rep: ``8`` ints: each corner's representative corner.
        kept: ``6`` bools: which :data:`HEX_QUADS` have a plane.

    Returns:
        ``corners`` (the representatives, ascending), ``edges`` (corner pairs ``a < b`` in
        order of first use) and ``faces`` (``(quad index, [(edge index, forward), ...])``),
        as :func:`fabgen.fabrication.solids.panel_solid` builds them.
    """
    edges: list[tuple[int, int]] = []
    index: dict[tuple[int, int], int] = {}
    faces = []
    for k, quad in enumerate(HEX_QUADS.tolist()):
        ids = [rep[c] for c in quad]
        poly = [a for j, a in enumerate(ids) if a != ids[j - 1]]
        if len(poly) < 3 or not kept[k]:
            continue  # the face collapsed to an edge or a point
        loop = []
        for j, a in enumerate(poly):
            b = poly[(j + 1) % len(poly)]
            key = (a, b) if a < b else (b, a)
            if key not in index:
                index[key] = len(edges)
                edges.append(key)
            loop.append((index[key], a == key[0]))
        faces.append((k, loop))
    return sorted(set(rep)), edges, faces


def _template(corners: list, edges: list, faces: list, coloured: bool) -> _Template:
    """The entities of one solid of this topology and of its product (see the module)."""
    t = _Template()
    t.topology = (corners, edges, faces)
    point, vertex = {}, {}
    for c in corners:
        point[c] = t.entity("CARTESIAN_POINT('',", *t.xyz(), ")")
        vertex[c] = t.entity("VERTEX_POINT('',", *t.ref(point[c]), ")")
    curve = []
    for a, b in edges:
        direction = t.entity("DIRECTION('',", *t.xyz(), ")")
        vector = t.entity("VECTOR('',", *t.ref(direction), ",1.)")
        line = t.entity("LINE('',", *t.ref(point[a]), ",", *t.ref(vector), ")")
        curve.append(
            t.entity(
                "EDGE_CURVE('',",
                *t.ref(vertex[a]),
                ",",
                *t.ref(vertex[b]),
                ",",
                *t.ref(line),
                ",.T.)",
            )
        )
    advanced = []
    for _, loop in faces:
        e, forward = loop[0]  # the plane through the loop's first corner
        first = point[edges[e][0] if forward else edges[e][1]]
        normal = t.entity("DIRECTION('',", *t.xyz(), ")")
        axis = t.entity("AXIS2_PLACEMENT_3D('',", *t.ref(first), ",", *t.ref(normal), ",$)")
        plane = t.entity("PLANE('',", *t.ref(axis), ")")
        oriented = [
            t.entity("ORIENTED_EDGE('',*,*,", *t.ref(curve[e]), ",.T.)" if fwd else ",.F.)")
            for e, fwd in loop
        ]
        edge_loop = t.entity("EDGE_LOOP('',", *t.refs(oriented), ")")
        bound = t.entity("FACE_OUTER_BOUND('',", *t.ref(edge_loop), ",.T.)")
        advanced.append(t.entity("ADVANCED_FACE('',(", *t.ref(bound), "),", *t.ref(plane), ",.T.)"))
    shell = t.entity("CLOSED_SHELL('',", *t.refs(advanced), ")")
    solid = t.entity("MANIFOLD_SOLID_BREP('',", *t.ref(shell), ")")
    product = t.entity("PRODUCT('", ("n", 0), "','", ("n", 0), f"','',(#{_PRODUCT_CONTEXT}))")
    formation = t.entity("PRODUCT_DEFINITION_FORMATION('','',", *t.ref(product), ")")
    definition = t.entity("PRODUCT_DEFINITION('design','',", *t.ref(formation), f",#{_PD_CONTEXT})")
    shape = t.entity("PRODUCT_DEFINITION_SHAPE('','',", *t.ref(definition), ")")
    brep = t.entity(
        f"ADVANCED_BREP_SHAPE_REPRESENTATION('',(#{_ORIGIN},", *t.ref(solid), f"),#{_CONTEXT})"
    )
    t.entity("SHAPE_DEFINITION_REPRESENTATION(", *t.ref(shape), ",", *t.ref(brep), ")")
    usage = t.entity(
        "NEXT_ASSEMBLY_USAGE_OCCURRENCE('",
        ("k", 0),
        "','",
        ("n", 0),
        f"','',#{_ROOT_PD},",
        *t.ref(definition),
        ",$)",
    )
    placement = t.entity(
        "PRODUCT_DEFINITION_SHAPE('Placement','Placement of an item',", *t.ref(usage), ")"
    )
    relation = t.entity(
        "( REPRESENTATION_RELATIONSHIP('','',",
        *t.ref(brep),
        f",#{_ROOT_SR}) REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION(#{_IDENTITY}) "
        "SHAPE_REPRESENTATION_RELATIONSHIP() )",
    )
    t.entity(
        "CONTEXT_DEPENDENT_SHAPE_REPRESENTATION(", *t.ref(relation), ",", *t.ref(placement), ")"
    )
    if coloured:
        t.entity("STYLED_ITEM('color',(#", ("c", 0), "),", *t.ref(solid), ")")
    t.product, t.solid = product, solid
    return t


def _string(value: str) -> str:
    """``value`` as the inside of a STEP string (ISO 10303-21: ``''``, ``\\\\``, ``\\X2\\``)."""
    out = []
    for ch in value:
        code = ord(ch)
        if 0x20 <= code < 0x7F:
            out.append({"'": "''", "\\": "\\\\"}.get(ch, ch))
        elif code < 0x10000:
            out.append(f"\\X2\\{code:04X}\\X0\\")
        else:
            out.append(f"\\X4\\{code:08X}\\X0\\")
    return "".join(out)


def _strings(values: Sequence[str]) -> np.ndarray:
    """``(n, w) uint8``: :func:`_string` of each value (ASCII), NUL-padded (in one pass
    when all are plain)."""
    text = "\n".join(values)
    if (
        text.isascii()
        and text.replace("\n", "").isprintable()
        and text.count("\n") == max(len(values) - 1, 0)
    ):
        out = text.replace("\\", "\\\\").replace("'", "''").split("\n") if values else []
    else:  # rare: names with other characters, escaped one by one
        out = [_string(v) for v in values]
    text = np.array(out, dtype="S").reshape(len(out))  # (S1 for none or all empty)
    return text.view(np.uint8).reshape(len(out), text.dtype.itemsize)


def _objects(items: list) -> np.ndarray:
    """A 1-D object array of ``items`` (never an array of arrays)."""
    out = np.empty(len(items), dtype=object)
    out[:] = items
    return out


def _reals(x: np.ndarray) -> np.ndarray:
    """STEP REALs of ``x``: Python's shortest round-trip ``repr`` (exact), with the ``.``
    and upper-case ``E`` that ISO 10303-21 asks for; an object array of ``x``'s shape."""
    flat = np.asarray(x, dtype=float).ravel()
    out = _objects("\n".join(map(repr, flat.tolist())).split("\n") if flat.size else [])
    mag = np.abs(flat)
    exponent = ((mag < 1e-4) & (mag > 0)) | (mag >= 1e16)  # where repr writes 1e-05
    if exponent.any():  # 1e-05 -> 1.E-05, 2.5e-07 -> 2.5E-07 (only these: a regex is slow)
        text = "\n".join(map(repr, flat[exponent].tolist()))
        out[exponent] = _EXPONENT.sub(r"\1.e", text).replace("e", "E").split("\n")
    return out.reshape(np.shape(x))


def _triples(x: np.ndarray) -> np.ndarray:
    """``(m, T, w) uint8``: the STEP REALs of :func:`_reals` of ``x`` ``(m, T, 3)``, each
    triple written ``x,y,z`` (NUL-padded): :func:`fabgen.export.digits.float_rows`, with
    the triples holding a value ``repr`` writes with an exponent (STEP: ``1.E-05``) redone
    by :func:`_reals`."""
    m, count = x.shape[:2]
    flat = np.asarray(x, dtype=float).reshape(-1, 3)
    text = digits.float_rows(flat)
    mag = np.abs(flat)
    odd = np.any(((mag < 1e-4) & (mag > 0)) | (mag >= 1e16), axis=1)  # as _reals
    if odd.any():
        fixed = [",".join(r).encode("ascii") for r in _reals(flat[odd]).tolist()]
        wide = max(text.shape[1], *map(len, fixed))
        text = np.pad(text, ((0, 0), (0, wide - text.shape[1])))
        text[odd] = np.array(fixed, dtype=f"S{wide}").view(np.uint8).reshape(-1, wide)
    return text.reshape(m, count, -1)


def _coordinates(
    vertices: np.ndarray, corners: list, edges: list, faces: list, normal: np.ndarray
) -> np.ndarray:
    """``(m, K) float``: each solid's template coordinates (corners, mm; edge directions;
    face normals)."""
    m = len(vertices)
    a, b = np.array(edges, dtype=int).reshape(-1, 2).T
    d = vertices[:, b] - vertices[:, a]
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    planes = normal[:, [quad for quad, _ in faces]]
    return np.concatenate(
        [vertices[:, corners].reshape(m, -1), d.reshape(m, -1), planes.reshape(m, -1)], axis=1
    )


def _head(name: str, timestamp: str, uncertainty: str, colours: np.ndarray) -> str:
    """The header and the shared entities: contexts, units, the identity placement, the
    assembly's product (entities 1 .. 20) and one style per colour (7 entities each)."""
    lines = [
        "ISO-10303-21;",
        "HEADER;",
        "FILE_DESCRIPTION(('fabgen panels'),'2;1');",
        f"FILE_NAME('{name}','{_string(timestamp)}',(''),(''),'fabgen','fabgen','');",
        "FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));",
        "ENDSEC;",
        "DATA;",
        "#1=APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#2);",
        "#2=APPLICATION_CONTEXT('core data for automotive mechanical design processes');",
        "#3=PRODUCT_CONTEXT('',#2,'mechanical');",
        "#4=PRODUCT_DEFINITION_CONTEXT('part definition',#2,'design');",
        "#5=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );",
        "#6=( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) );",
        "#7=( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() );",
        f"#8=UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE({uncertainty}),#5,"
        "'distance_accuracy_value','confusion accuracy');",
        "#9=( GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#8)) "
        "GLOBAL_UNIT_ASSIGNED_CONTEXT((#5,#6,#7)) REPRESENTATION_CONTEXT('Context #1',"
        "'3D Context with UNIT and UNCERTAINTY') );",
        "#10=CARTESIAN_POINT('',(0.,0.,0.));",
        "#11=DIRECTION('',(0.,0.,1.));",
        "#12=DIRECTION('',(1.,0.,0.));",
        "#13=AXIS2_PLACEMENT_3D('',#10,#11,#12);",
        "#14=ITEM_DEFINED_TRANSFORMATION('','',#13,#13);",
        f"#15=PRODUCT('{name}','{name}','',(#3));",
        "#16=PRODUCT_DEFINITION_FORMATION('','',#15);",
        "#17=PRODUCT_DEFINITION('design','',#16,#4);",
        "#18=PRODUCT_DEFINITION_SHAPE('','',#17);",
        "#19=SHAPE_REPRESENTATION('',(#13),#9);",
        "#20=SHAPE_DEFINITION_REPRESENTATION(#18,#19);",
    ]
    rgb = _reals(colours)
    for k, (r, g, b) in enumerate(rgb.tolist()):
        i = _N_HEAD + 1 + _STYLE_LENGTH * k
        lines += [
            f"#{i}=COLOUR_RGB('',{r},{g},{b});",
            f"#{i + 1}=FILL_AREA_STYLE_COLOUR('',#{i});",
            f"#{i + 2}=FILL_AREA_STYLE('',(#{i + 1}));",
            f"#{i + 3}=SURFACE_STYLE_FILL_AREA(#{i + 2});",
            f"#{i + 4}=SURFACE_SIDE_STYLE('',(#{i + 3}));",
            f"#{i + 5}=SURFACE_STYLE_USAGE(.BOTH.,#{i + 4});",
            f"#{i + 6}=PRESENTATION_STYLE_ASSIGNMENT((#{i + 5}));",
        ]
    return "\n".join(lines) + "\n"


def _check(vertices: np.ndarray, names: Sequence[str], colors: np.ndarray | None) -> None:
    """Raise ValueError unless the arguments of :func:`write_hexahedra_step` fit together."""
    if vertices.ndim != 3 or vertices.shape[1:] != (8, 3):
        raise ValueError(f"expected (n, 8, 3) hexahedron corners, got {vertices.shape}")
    if not np.isfinite(vertices).all():
        raise ValueError("hexahedron corners must be finite")
    if len(names) != len(vertices):
        raise ValueError(f"{len(names)} names for {len(vertices)} solids")
    if colors is not None and (
        colors.shape[0] != len(vertices) or colors.shape[1:] not in ((3,), (4,))
    ):
        raise ValueError(f"colors must be ({len(vertices)}, 3|4), got {colors.shape}")


def write_hexahedra_step(
    path: str | PathLike[str],
    name: str,
    vertices: np.ndarray,
    names: Sequence[str],
    colors: np.ndarray | None = None,
    *,
    timestamp: str = STEP_TIMESTAMP,
) -> Path:
    """Write hexahedra as a STEP AP214 assembly of named, coloured solids (see the module).

    Args:
        path: the ``.step`` file to write.
        name: the assembly's product name (and the header's file name).
        vertices: ``(n, 8, 3) float, mm``: convex hexahedra in the layout of ``HEX_TRIANGLES``
            (front quad 0-3 counter-clockwise seen from the front, back quad 4-7 behind
            it), every face planar; corners within ``MERGE_TOLERANCE`` become one vertex.
        names: ``n`` product names, e.g. ``panel_names(range(n))``.
        colors: ``(n, 3|4)`` RGB(A) in ``[0, 1]`` (alpha is not written), or None.
        timestamp: the header's FILE_NAME time stamp (fixed by default: deterministic bytes).

    Returns:
        The path written.

    Raises:
        ValueError: the shapes do not fit, a corner is not finite or a face is not planar.
    """
    path = Path(path)
    vertices = np.asarray(vertices, dtype=float)
    rgb = None if colors is None else np.asarray(colors, dtype=float)
    _check(vertices, names, rgb)
    n = len(vertices)
    if n:
        rep, normal, _, tol = hex_faces(vertices)
    else:
        rep, normal, tol = np.zeros((0, 8), int), np.zeros((0, 6, 3)), [0.0]
    style = np.zeros(n, dtype=int)
    colours = np.zeros((0, 3))
    if rgb is not None:
        colours, style = _unique_rows(rgb[:, :3])
    uncertainty = _reals(np.array([max(1e-7, float(np.max(tol)))]))[0]
    with open_output(path) as out:
        out.write(_head(_string(name), timestamp, uncertainty, colours).encode("ascii"))
        first = _N_HEAD + 1 + _STYLE_LENGTH * len(colours)
        kept = np.any(normal != 0, axis=2)
        patterns, group = _unique_rows(np.concatenate([rep, kept], axis=1))
        templates = [
            _template(*_topology(p[:8].tolist(), p[8:].tolist()), rgb is not None) for p in patterns
        ]
        size = np.array([t.count for t in templates], dtype=int)[group]
        base = first + np.concatenate([[0], np.cumsum(size)[:-1]]).astype(int)
        last = first + int(size.sum())  # the first entity after the solids
        labels = _strings(names)
        table = digits.naturals(last)  # every entity, usage and style number is below last
        usage = np.arange(1, n + 1)
        styles = _N_HEAD + _STYLE_LENGTH * (style.reshape(-1) + 1)  # (unused without colours)
        for s, e in _spans(group, base, base + size - 1):
            columns = (labels[s:e], usage[s:e], styles[s:e])
            out.write(
                _chunk(templates, group[s:e], base[s:e], vertices[s:e], normal[s:e], columns, table)
            )
        products = [15] + (base + [templates[g].product for g in group]).tolist()
        tail = [
            "PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#" + ",#".join(map(str, products)) + "))"
        ]
        if rgb is not None and n:
            items = (base + size - 1).tolist()  # the last entity of each solid's block
            tail.append(
                "MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION('',(#"
                + ",#".join(map(str, items))
                + f"),#{_CONTEXT})"
            )
        out.write("".join(f"#{last + k}={t};\n" for k, t in enumerate(tail)).encode("ascii"))
        out.write(b"ENDSEC;\nEND-ISO-10303-21;\n")
    return path


def _unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(a, axis=0, return_inverse=True)`` of ``a`` ``(n, k)`` (numbers, no NaN):
    the distinct rows in lexicographic order and each row's index among them, by one
    ``lexsort`` (``np.unique`` along an axis sorts the rows as records, slower)."""
    if not len(a):
        return a[:0], np.zeros(0, dtype=np.int64)
    order = np.lexsort(a.T[::-1])
    ranked = a[order]
    new = np.concatenate([[True], np.any(ranked[1:] != ranked[:-1], axis=1)])
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return ranked[new], inverse


def _spans(group: np.ndarray, first: np.ndarray, last: np.ndarray) -> list[tuple[int, int]]:
    """The solids in chunks ``[s, e)`` of at most :data:`_CHUNK`: runs of one template whose
    own entity numbers (``first .. last``, ``(n,) int`` each) have one count of digits, so
    that a chunk's fields are as wide as their text, with no NUL to drop; runs shorter than
    :data:`_RUN` join the next (a few NULs: cheaper than a chunk), and mixed templates
    (runs of fewer than :data:`_RUN` solids on average) are chunks of mixed widths."""
    n = len(group)
    key = group.astype(np.int64) * 32 + np.searchsorted(_POWERS, first, side="right")
    key = key * 32 + np.searchsorted(_POWERS, last, side="right")
    cut = (np.flatnonzero(key[1:] != key[:-1]) + 1).tolist()
    if len(cut) > 8 + n // _RUN:
        cut = []
    ends, at = [0], 0
    for e in [*cut, n]:
        if e - at >= _RUN or e == n:
            ends.append(e)
            at = e
    runs = zip(ends[:-1], ends[1:], strict=True)
    return [(s, min(e, s + _CHUNK)) for a, e in runs for s in range(a, e, _CHUNK)]


#: Solids in a chunk at least, where a run of solids of one layout is cut off (see _spans).
_RUN = 64


#: ``10 ** k``: digit counts by ``searchsorted``.
_POWERS = 10 ** np.arange(1, 19, dtype=np.int64)


def _digit_count(a: np.ndarray) -> int:
    """Digits of the largest of ``a`` (``int >= 0``; 1 for none)."""
    return 1 + int(np.searchsorted(_POWERS, int(a.max()), side="right")) if a.size else 1


def _chunk(
    templates: list[_Template],
    group: np.ndarray,
    base: np.ndarray,
    vertices: np.ndarray,
    normal: np.ndarray,
    columns: tuple[np.ndarray, np.ndarray, np.ndarray],
    table: np.ndarray,
) -> bytes:
    """The text of consecutive solids, each its group's template filled in, in order.

    Each group's solids are rows of bytes (:class:`~fabgen.export.templated.ByteRecord`,
    every field as wide as its longest text): the numbers gathered from ``table``
    (:func:`~fabgen.export.digits.naturals`), the coordinates printed at once, the
    ``columns`` (names ``(m, w) uint8``, usage numbers, colour styles ``(m,) int``) copied,
    each kind of field in one structured copy.
    """
    labels, usage, styles = columns
    m = len(group)
    kinds = np.unique(group).tolist()
    parts = []
    for g in kinds:
        t = templates[g]
        at = np.arange(m) if len(kinds) == 1 else np.flatnonzero(group == g)
        kind, arg = np.array(t.kind), np.array(t.arg, dtype=np.int64)
        whole = np.flatnonzero(np.isin(kind, ("i", "k", "c")))
        number = np.empty((len(at), len(whole)), dtype=np.int64)
        width = np.zeros(len(kind), dtype=np.int64)
        for k, first in (("i", base), ("k", usage), ("c", styles)):
            of = kind[whole] == k  # own entities: base + arg; usage and style: the column
            number[:, of] = first[at, None] + (arg[whole[of]] if k == "i" else 0)
            width[whole[of]] = _digit_count(number[:, of])
        corners, edges, faces = t.topology
        xyz = _coordinates(vertices[at], corners, edges, faces, normal[at])
        text = _triples(xyz.reshape(len(at), -1, 3))
        real = np.flatnonzero(kind == "f")
        width[real] = np.count_nonzero(text, axis=2).max(axis=0, initial=1)[arg[real]]
        named = np.flatnonzero(kind == "n")
        width[named] = labels.shape[1]
        record = ByteRecord([x.encode("ascii") for x in t.text], width)
        rows = record.rows(len(at))
        wide = table.shape[1]  # numbers: the last digits of their table rows
        offsets = wide * np.arange(len(whole)) + wide - width[whole]
        numbers = table.view(f"S{wide}").reshape(-1)[number]  # (a gather of whole rows)
        record.put(rows, whole, numbers.view(np.uint8), offsets)
        record.put(rows, real, text, text.shape[2] * arg[real])
        record.put(rows, named, labels[at], np.zeros(len(named), dtype=np.int64))
        parts.append((at, rows))
    if len(parts) == 1:
        return text_of(parts[0][1])
    out = np.zeros((m, max(rows.shape[1] for _, rows in parts)), dtype=np.uint8)
    for at, rows in parts:  # rows of different widths: NUL-padded to the widest
        out[at, : rows.shape[1]] = rows
    return text_of(out)
