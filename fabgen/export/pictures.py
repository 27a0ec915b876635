"""Pictures of the fold without a browser: a strip of states (PNG) and an animation (GIF).

The states are drawn together by :func:`fabgen.export.render.render_states` from one camera
fitted to the whole motion (:func:`fabgen.export.camera.fit_view`), so every frame has the same
direction, centre and scale; the input curve is carried along by the fold
(:func:`fabgen.export.carried_curve.curve_in_states`) and drawn in red. The output files are
deterministic: the same input gives byte-identical PNG and GIF files (Pillow writes no
timestamps; the GIF uses one palette).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager, ExitStack, nullcontext
from functools import cache
from pathlib import Path
from threading import Event

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from fabgen.atomic import open_output
from fabgen.export.camera import Framing, View, fit_framing
from fabgen.export.carried_curve import curve_in_states
from fabgen.export.render import drawn_pixels, face_lut, render_states
from fabgen.fabrication.threads import run_parts, sweep_threads, using_threads
from fabgen.geometry.mesh import CreasePattern, Motion
from fabgen.palette import BACKGROUND, sheet_colors_rgb8

__all__ = [
    "GIF_FRAME_MS",
    "GIF_HOLD_MS",
    "GIF_SIZE",
    "motion_framing",
    "motion_gif",
    "motion_pictures",
    "motion_strip_png",
]

_LABEL_INK = (40, 40, 40)
#: The GIF's ``(width, height)``, px, and the durations of its frames and of its first and
#: last state, ms (:func:`motion_gif`'s defaults).
GIF_SIZE, GIF_FRAME_MS, GIF_HOLD_MS = (400, 400), 80, 600


@cache
def _font() -> ImageFont.ImageFont:
    """Pillow's default bitmap font, loaded once (each load decodes its image)."""
    loader = getattr(ImageFont, "load_default_imagefont", None)
    return loader() if loader is not None else ImageFont.load_default()


def _label(draw: ImageDraw.ImageDraw, text: str, box: tuple[int, int, int, int]) -> None:
    """Centre ``text`` in ``box`` ``(x0, y0, x1, y1)`` with the default bitmap font."""
    font = _font()
    left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
    x = box[0] + (box[2] - box[0] - (right - left)) // 2 - left
    y = box[1] + (box[3] - box[1] - (bottom - top)) // 2 - top
    draw.text((x, y), text, fill=_LABEL_INK, font=font)


def _fold_label(angle_rad: float) -> str:
    return f"fold {np.degrees(abs(angle_rad)):.1f}\N{DEGREE SIGN}"


def _setup(
    cp: CreasePattern,
    motion: Motion,
    curve: np.ndarray | None,
    carried: np.ndarray | None,
    size: tuple[int, int],
    framing: Framing | None,
) -> tuple[View, np.ndarray, np.ndarray | None]:
    if carried is None and curve is not None:
        carried = curve_in_states(cp, motion, curve)
    if framing is None:
        framing = motion_framing(cp, motion, carried)
    return framing.view(size), sheet_colors_rgb8(cp.face_sheet), carried


def motion_framing(cp: CreasePattern, motion: Motion, carried: np.ndarray | None) -> Framing:
    """The camera of every picture of ``motion`` (:func:`fabgen.export.camera.fit_view`'s),
    with the carried curve ``(s, k, 3) mm`` (or None) in frame: to compute it once for both."""
    states = np.asarray(motion.vertices, dtype=float)
    return fit_framing(states, cp.faces, reference=cp.vertices_3d, extra=carried)


def _strip_states(angles: np.ndarray, frames: int, design: float | None) -> np.ndarray:
    """Indices of ``frames`` states spread evenly over the motion, one of them the state
    nearest the designed fold angle ``design`` (rad), sorted and without repeats."""
    n = len(angles)
    picks = np.round(np.linspace(0, n - 1, min(frames, n))).astype(int)
    if design is not None and n > 2:
        closest = int(np.argmin(np.abs(np.abs(angles) - abs(design))))
        if closest not in picks:
            inner = np.arange(1, len(picks) - 1)  # keep the first and last state
            if len(inner):
                swap = inner[np.argmin(np.abs(picks[inner] - closest))]
                picks[swap] = closest
    return np.unique(picks)


def motion_strip_png(
    cp: CreasePattern,
    motion: Motion,
    path: Path,
    *,
    curve: np.ndarray | None = None,
    carried: np.ndarray | None = None,
    frames: int = 6,
    tile: tuple[int, int] = (320, 300),
    framing: Framing | None = None,
    lut: np.ndarray | None = None,
) -> None:
    """Write states of the motion side by side in one PNG, each labelled with its fold angle.

    The states are spread evenly over the motion from its first (flattest) to its last, with
    the one nearest the designed fold angle in place of the pick nearest to it; all are drawn
    with one camera (``fit_view``), so they are comparable. The label under each is the
    driver crease's fold angle, degrees.

    Args:
        cp: the crease pattern (faces and sheet colours).
        motion: its states.
        path: PNG file to write.
        curve: ``(k, 3) float, mm``: the input curve in the designed state's frame; drawn
            in red, carried along by the fold (``curve_in_states``).
        carried: ``(s, k, 3) float, mm``: the curve already carried into every state
            (``curve_in_states``), to compute it once for several pictures; used instead of
            ``curve``.
        frames: number of states shown, 5 to 8 (fewer if the motion has fewer states).
        tile: ``(width, height)`` of each state's picture, px, without its label.
        framing: the camera's direction and extent (:func:`motion_framing` of these
            states and the carried curve), to compute it once for several pictures.
        lut: the colour table of every state of ``motion`` seen in ``framing``'s
            direction (:func:`~fabgen.export.render.face_lut` with ``framing.rotation``
            and the sheets' colours), to compute it once for several pictures.

    Raises:
        ValueError: ``frames`` outside 5..8.
    """
    if not 5 <= frames <= 8:
        raise ValueError(f"frames must be 5 to 8, not {frames}")
    view, colors, carried = _setup(cp, motion, curve, carried, tile, framing)
    design = float(cp.fold_angle[cp.driver_edge]) if len(cp.fold_angle) else None
    picks = _strip_states(np.asarray(motion.driver_angle, dtype=float), frames, design)
    tw, th = tile
    label_h = 20
    sheet = Image.new("RGB", (tw * len(picks), th + label_h), BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    tiles = render_states(
        np.asarray(motion.vertices)[picks],
        cp.faces,
        size=tile,
        view=view,
        face_colors=colors,
        curves=None if carried is None else carried[picks],
        lut=None if lut is None else lut[picks],
    )
    # the tiles side by side: (s, h, w, 3) -> (h, s w, 3)
    sheet.paste(
        Image.fromarray(np.ascontiguousarray(tiles.transpose(1, 0, 2, 3)).reshape(th, -1, 3))
    )
    for i, s in enumerate(picks):
        _label(draw, _fold_label(motion.driver_angle[s]), (i * tw, th, (i + 1) * tw, th + label_h))
        if i:
            draw.line([(i * tw, 8), (i * tw, th + label_h - 8)], fill=(215, 215, 210))
    # zlib level 7: the same pixels in a file 1.5% larger than level 9, 3.5 times faster
    with open_output(Path(path)) as out:
        sheet.save(out, format="PNG", optimize=False, compress_level=7)


def _shared_palette(sample: np.ndarray) -> Image.Image:
    """One 255-colour palette for all frames (median cut over ``sample`` ``(m, 3) uint8``,
    pixels of theirs)."""
    side = int(np.ceil(np.sqrt(len(sample))))
    pad = np.empty((side * side, 3), dtype=np.uint8)
    pad[:] = BACKGROUND
    pad[: len(sample)] = sample
    mosaic = Image.fromarray(pad.reshape(side, side, 3))
    return mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)


def _palette_sample(
    pix: np.ndarray, rgb: np.ndarray, labels: np.ndarray, pic_h: int, step: int
) -> np.ndarray:
    """The palette's sample: the pixels ``[::4, ::4]`` of every ``step``-th frame (the
    picture of :func:`~fabgen.export.render.drawn_pixels` ``pix, rgb`` of ``pic_h`` rows
    over its ``labels`` ``(s, label_h, w, 3)``), frame after frame, row-major: ``(m, 3)``."""
    n, label_h, width = labels.shape[:3]
    rows = np.arange(0, pic_h + label_h, 4)
    sample = np.empty((len(range(0, n, step)), len(rows), len(range(0, width, 4)), 3), np.uint8)
    sample[:] = BACKGROUND
    sample[:, rows >= pic_h] = labels[::step, rows[rows >= pic_h] - pic_h, ::4]
    frame, rest = np.divmod(pix, pic_h * width)
    row, col = np.divmod(rest, width)
    on = (frame % step == 0) & (row % 4 == 0) & (col % 4 == 0)
    sample[frame[on] // step, row[on] // 4, col[on] // 4] = rgb[on]
    return sample.reshape(-1, 3)


def _palette_index(colors: np.ndarray, palette: Image.Image) -> np.ndarray:
    """Palette index ``(k,) uint8`` of colours ``(k, 3) uint8``, as ``Image.quantize``
    maps every pixel of that colour (a function of the colour alone, without dither)."""
    line = 1 << 12  # pixels per image row: a row of a million pixels is slow to decode
    pad = np.zeros((-(-max(len(colors), 1) // line) * line, 3), dtype=np.uint8)
    pad[: len(colors)] = colors
    image = Image.fromarray(pad.reshape(-1, line, 3))
    index = image.quantize(palette=palette, dither=Image.Dither.NONE)
    return np.asarray(index).reshape(-1)[: len(colors)]


def _indexed(index: np.ndarray, palette: Image.Image) -> Image.Image:
    """A ``P`` image of palette indices ``(h, w) uint8`` in ``palette``'s colours, as
    ``Image.quantize(palette=palette)`` makes it."""
    image = Image.frombuffer("P", index.shape[::-1], np.ascontiguousarray(index), "raw", "P", 0, 1)
    image.putpalette(palette.palette.palette, palette.palette.mode)
    return image


def motion_gif(
    cp: CreasePattern,
    motion: Motion,
    path: Path,
    *,
    curve: np.ndarray | None = None,
    carried: np.ndarray | None = None,
    size: tuple[int, int] = GIF_SIZE,
    frame_ms: int = GIF_FRAME_MS,
    hold_ms: int = GIF_HOLD_MS,
    supersample: int = 1,
    framing: Framing | None = None,
) -> None:
    """Write the fold as a looping GIF: flat to folded and back.

    The frames are the motion's states ``0 .. s-1`` then ``s-2 .. 1`` (``2 s - 2`` frames
    for ``s >= 2``), all from one camera (``fit_view``), each labelled with the driver
    crease's fold angle; the first and last state are held for ``hold_ms``. All frames share
    one palette, so the file is deterministic and the colours do not flicker.

    Args:
        cp: the crease pattern.
        motion: its states, from flat to folded.
        path: GIF file to write.
        curve: ``(k, 3) float, mm``: the input curve in the designed state's frame, drawn
            in red and carried along by the fold.
        carried: ``(s, k, 3) float, mm``: the curve already carried into every state, used
            instead of ``curve`` (as for ``motion_strip_png``).
        size: ``(width, height)`` of the animation, px.
        frame_ms: duration of each frame, ms.
        hold_ms: duration of the first and the last state, ms.
        supersample: as for ``render_state``. 1 by default: the frames are reduced to one
            255-colour palette anyway, and the GIF draws ``2 s - 2`` states where the PNG
            draws 5 to 8, so it renders at its own resolution (a quarter of the pixels of
            the PNG's 2x).
        framing: as for ``motion_strip_png``.
    """
    drawn = _gif_drawn(cp, motion, curve, carried, size, supersample, framing)
    _gif_file(drawn, motion, path, frame_ms, hold_ms)


_GIF_LABEL_H = 18  # px under each frame of the GIF, for its fold angle
#: Faces times states from which :func:`motion_pictures` works in threads (10,000 panels'
#: 48 states, not 1,000's): each hand-over of the interpreter lock waits for a core, and on
#: a small motion those waits outweigh the work done beside (docs/benchmarks.md, "Threads")
_THREADED_WORK = 1 << 17


def _gif_drawn(
    cp: CreasePattern,
    motion: Motion,
    curve: np.ndarray | None,
    carried: np.ndarray | None,
    size: tuple[int, int],
    supersample: int,
    framing: Framing | None,
    lut: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """:func:`motion_gif`'s states drawn (:func:`~fabgen.export.render.drawn_pixels`, in
    every thread; ``lut`` as for :func:`motion_strip_png`): the pixels, their colours and
    the animation's ``(width, height)``."""
    width, height = size
    pic = (width, height - _GIF_LABEL_H)
    view, colors, carried = _setup(cp, motion, curve, carried, pic, framing)
    pix, rgb = drawn_pixels(
        motion.vertices,
        cp.faces,
        size=pic,
        view=view,
        face_colors=colors,
        curves=carried,
        supersample=supersample,
        lut=lut,
    )
    return pix, rgb, size


def _gif_file(
    drawn: tuple[np.ndarray, np.ndarray, tuple[int, int]],
    motion: Motion,
    path: Path,
    frame_ms: int,
    hold_ms: int,
) -> None:
    """:func:`motion_gif`'s labels, palette, frames and file from its :func:`_gif_drawn`."""
    pix, rgb, (width, height) = drawn
    label_h = _GIF_LABEL_H
    pic = (width, height - label_h)
    n = len(motion.vertices)
    order = list(range(n)) + list(range(n - 2, 0, -1))
    band = Image.new("RGB", (width, label_h), BACKGROUND)
    labels = np.empty((n, label_h, width, 3), dtype=np.uint8)
    for s in range(n):  # a label per state: text drawn by Pillow
        label = band.copy()
        _label(ImageDraw.Draw(label), _fold_label(motion.driver_angle[s]), (0, 0, width, label_h))
        labels[s] = np.asarray(label)
    palette = _shared_palette(_palette_sample(pix, rgb, labels, pic[1], max(n // 12, 1)))
    # the frames as palette indices, mapped colour by colour as quantize maps every pixel:
    # only the drawn pixels and the labels, the rest is the background's index
    frames = np.empty((n, height, width), dtype=np.uint8)
    frames[:, : pic[1]] = _palette_index(np.array([BACKGROUND], dtype=np.uint8), palette)[0]
    frame, rest = np.divmod(pix, pic[1] * width)
    frames.reshape(-1)[frame * (height * width) + rest] = _palette_index(rgb, palette)
    frames[:, pic[1] :] = _palette_index(labels.reshape(-1, 3), palette).reshape(labels.shape[:3])
    quantized = [_indexed(f, palette) for f in frames]
    images = [quantized[s] for s in order]
    durations = [hold_ms if s in (0, n - 1) else frame_ms for s in order]
    with open_output(Path(path)) as out:
        images[0].save(
            out,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=durations,
            loop=0,
            optimize=False,
            disposal=1,
        )


def motion_pictures(
    cp: CreasePattern,
    motion: Motion,
    paths: Mapping[str, Path],
    *,
    curve: Callable[[], np.ndarray],
    timer: Callable[[str], AbstractContextManager[object]] | None = None,
) -> None:
    """:func:`motion_strip_png` and :func:`motion_gif` with their defaults, both from one
    carried curve and camera, in :func:`~fabgen.fabrication.threads.sweep_threads` threads;
    the same files as one after the other.

    The curve is carried while the states' camera and colours are made beside it (they
    do not depend on it, only the camera's extent does); the GIF's states
    are drawn in every thread, then its palette and file are made beside the PNG (drawn
    in one thread): the work that keeps the interpreter lock overlaps the work that does
    not.

    Args:
        cp, motion: as for :func:`motion_gif`.
        paths: the files to write: ``"png"``, ``"gif"`` or both.
        curve: gives the input curve ``(k, 3) float, mm`` (as ``curve`` of
            :func:`motion_gif`); called once, in this thread.
        timer: ``timer("png")`` and ``timer("gif")`` are entered while each picture is
            made (in the thread that makes it), to time them.
    """
    timer = timer or (lambda key: nullcontext())
    small = len(cp.faces) * len(motion.vertices) < _THREADED_WORK
    if small and sweep_threads() > 1:
        with using_threads(1):  # all in this thread
            return motion_pictures(cp, motion, paths, curve=curve, timer=timer)
    threads = sweep_threads()

    def first(part: str, stop: Event) -> object:
        if part == "carried":
            return curve_in_states(cp, motion, curve())
        states = motion_framing(cp, motion, None)  # their box; the curve's added below
        # the colours need the camera's direction only, not the curve's box
        colors = sheet_colors_rgb8(cp.face_sheet)
        return states, face_lut(motion.vertices, cp.faces, states.rotation, colors)

    carried, (states, lut) = run_parts(first, ["carried", "states"])
    framing = states.including(carried)
    png, gif = paths.get("png"), paths.get("gif")

    def strip(n: int) -> None:
        with timer("png"), using_threads(n):  # a context variable is per thread
            motion_strip_png(cp, motion, png, carried=carried, framing=framing, lut=lut)

    if gif is None:
        strip(threads)
        return
    with ExitStack() as gif_time:
        gif_time.enter_context(timer("gif"))
        drawn = _gif_drawn(cp, motion, None, carried, GIF_SIZE, 1, framing, lut)

        def rest(part: str, stop: Event) -> None:
            if part == "png":
                strip(1)
            else:
                with gif_time:  # its time ends with its file, not with the PNG
                    _gif_file(drawn, motion, gif, GIF_FRAME_MS, GIF_HOLD_MS)

        run_parts(rest, ["gif", "png"] if png is not None else ["gif"])
