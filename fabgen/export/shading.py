"""The flat Lambert colours of the pictures' faces: a colour table per state.

:func:`face_lut` gives, for each state of a motion seen in one direction, each face's colour
plain and outlined (front or back colour, shaded by its normal). It works a few states at a
time in one set of arrays reused from piece to piece: at 100,000 panels the whole motion's
temporaries at once were 2 GB of new pages, and on this VM each page's first touch is a
fault of 1.5-8 us (the host reclaims idle memory); a new array per piece is no better in a
worker thread, whose memory is given back as soon as it is freed.
"""

from __future__ import annotations

import numpy as np

from fabgen.export.camera import row_product
from fabgen.palette import BACKGROUND, back_tint

__all__ = ["AMBIENT", "EDGE_SHADE", "LIGHT", "face_lut"]

#: Unit direction towards the light in camera coordinates (x right, y up, z to the viewer).
LIGHT: np.ndarray = np.array([-0.35, 0.55, 0.76]) / np.linalg.norm([-0.35, 0.55, 0.76])
#: Share of a colour that is lit regardless of the light direction.
AMBIENT = 0.45
#: Outline pixels: the panel colour times this.
EDGE_SHADE = 0.6
_LUT_CHUNK = 1 << 16  # faces times states made at once: 20 work arrays of 0.5-1 MB


def face_lut(
    states: np.ndarray, faces: np.ndarray, rotation: np.ndarray, face_colors: np.ndarray
) -> np.ndarray:
    """Colour table of every state ``(s, n, 3)`` seen with the camera axes ``rotation``
    ``(3, 3)`` (:attr:`~fabgen.export.camera.View.rotation`): ``(s, 1 + 2 f, 3) uint8``, 0
    the background, then each face plain and outlined (front or back colour, flat Lambert
    shade ``AMBIENT + (1 - AMBIENT) |n . LIGHT|``). Each state's rows are its own: a table
    of all states holds those of any group of them."""
    states = np.asarray(states, dtype=float).reshape(-1, *np.shape(states)[-2:])
    faces = np.asarray(faces, dtype=int).reshape(-1, 4)
    front = np.asarray(face_colors, dtype=float).reshape(-1, 3)
    back = back_tint(front)
    lut = np.empty((len(states), 1 + 2 * len(faces), 3), dtype=np.uint8)
    lut[:, 0] = BACKGROUND
    if len(faces) and len(states):
        step = min(max(1, _LUT_CHUNK // len(faces)), len(states))
        work = _Work(step, states.shape[1], len(faces))
        colors = [(np.ascontiguousarray(front[:, c]), back[:, c].copy()) for c in range(3)]
        for a in range(0, len(states), step):
            _lut_rows(states[a : a + step], faces, rotation, colors, lut[a : a + step], work)
    return lut


class _Work:
    """:func:`face_lut`'s arrays for ``s`` states of ``n`` vertices and ``f`` faces, made
    once per table; a piece of fewer states uses their first rows."""

    def __init__(self, s: int, n: int, f: int):
        self.planes = np.empty((3, s, n))
        self.flat = np.empty((11, s, f))  # corner differences, cross product, two spare
        self.normals = np.empty((2, s, f, 3))  # in the world, then in the camera
        self.facing = np.empty((s, f), dtype=bool)

    def of(self, s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The arrays for ``s`` states: coordinate planes ``(3, s, n)``, ``(11, s, f)``,
        normals ``(2, s, f, 3)``, facing ``(s, f) bool``."""
        return self.planes[:, :s], self.flat[:, :s], self.normals[:, :s], self.facing[:s]


def _face_normals(states: np.ndarray, faces: np.ndarray, work: _Work | None = None) -> np.ndarray:
    """``face_normals(states, faces)`` ``(s, f, 3)``, bit for bit (the same differences,
    cross product, norm and quotients), from the corners gathered per coordinate plane:
    ``(s, f)`` rows, not the ``(s, f, 4, 3)`` corner array, half the time; in ``work``'s
    arrays (new ones if None)."""
    work = work or _Work(len(states), states.shape[1], len(faces))
    planes, flat, normals = work.of(len(states))[:3]
    a, b, n, g, t = flat[0:3], flat[3:6], flat[6:9], flat[9], flat[10]
    for k in range(3):
        np.copyto(planes[k], states[..., k])
        for d, (hi, lo) in ((a, (2, 0)), (b, (3, 1))):  # corner 2 - 0, corner 3 - 1
            np.take(planes[k], faces[:, hi], axis=1, out=g)
            np.take(planes[k], faces[:, lo], axis=1, out=t)
            np.subtract(g, t, out=d[k])
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):  # n_k = a_i b_j - a_j b_i
        np.subtract(np.multiply(a[i], b[j], out=g), np.multiply(a[j], b[i], out=t), out=n[k])
    # np.linalg.norm's sum of squares over the last axis of three: ((x + y) + z)
    np.add(np.multiply(n[0], n[0], out=g), np.multiply(n[1], n[1], out=t), out=g)
    np.sqrt(np.add(g, np.multiply(n[2], n[2], out=t), out=g), out=g)
    for k in range(3):
        np.divide(n[k], g, out=normals[0, ..., k])
    return normals[0]


def _lut_rows(
    states: np.ndarray,
    faces: np.ndarray,
    rotation: np.ndarray,
    colors: list[tuple[np.ndarray, np.ndarray]],
    lut: np.ndarray,
    work: _Work,
) -> None:
    """:func:`face_lut`'s face rows of ``states`` ``(s, n, 3)`` into ``lut`` ``(s, 1 + 2 f,
    3)``, from each channel's front and back colours ``(f,) float``."""
    flat, normals, facing = work.of(len(states))[1:]
    # (s, f, 3) @ (3, 3), a product per state: a (s f, 3) one is many times slower
    cam = row_product(_face_normals(states, faces, work), rotation.T, out=normals[1])
    np.nan_to_num(cam, copy=False)
    np.greater_equal(cam[..., 2], 0, out=facing)
    shade, rgb, rounded = flat[9], flat[10], flat[0]  # the normals' spare arrays
    np.matmul(cam, LIGHT, out=shade)
    np.add(AMBIENT, np.multiply(1 - AMBIENT, np.abs(shade, out=shade), out=shade), out=shade)
    for c, (face, back) in enumerate(colors):  # a channel at a time: along the faces
        np.copyto(rgb, back)
        np.copyto(rgb, face, where=facing)
        rgb *= shade
        np.clip(np.round(rgb, out=rounded), 0, 255, out=rounded)  # into the table
        lut[:, 1::2, c] = rounded
        rgb *= EDGE_SHADE  # outlined
        np.clip(np.round(rgb, out=rounded), 0, 255, out=rounded)
        lut[:, 2::2, c] = rounded
