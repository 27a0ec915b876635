"""The batched placement of single-stroke texts: the same numbers as one text at a time."""

from __future__ import annotations

import numpy as np

from fabgen.export.stroke_font import (
    _local_text,
    _rotation,
    placed_texts,
    text_box_corners,
    text_lines,
)


def _one_line_at_a_time(text, centre, angle, height):
    """The lines as turned one by one (how the files' numbers were first made)."""
    lines, _ = _local_text(text, height)
    if angle == 0.0:
        return [p + centre for p in lines]
    return [p @ _rotation(angle).T + centre for p in lines]


def test_placed_texts_match_one_by_one():
    rng = np.random.default_rng(7)
    n = 300
    texts = [str(t) for t in rng.choice(["M", "V", "o", "17", "408", "9", "1234", "", "M"], n)]
    centres = rng.uniform(-500.0, 500.0, (n, 2))
    angles = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(-np.pi, np.pi, n))
    heights = [float(h) for h in rng.choice([1.2, 1.5, 2.0, 3.0], n)]
    lines, boxes = placed_texts(texts, centres, angles, heights)
    assert boxes.shape == (n, 4, 2)
    for i in range(n):
        args = (texts[i], centres[i], float(angles[i]), heights[i])
        want = _one_line_at_a_time(*args)
        assert len(lines[i]) == len(want)
        for got, one, ref in zip(lines[i], text_lines(*args), want, strict=True):
            assert got.tobytes() == ref.tobytes()  # bit for bit: the files stay the same
            assert one.tobytes() == ref.tobytes()
            assert not got.flags.writeable
        assert boxes[i].tobytes() == text_box_corners(*args).tobytes()


def test_placed_texts_empty():
    lines, boxes = placed_texts([], np.zeros((0, 2)), np.zeros(0), [])
    assert lines == [] and boxes.shape == (0, 4, 2)
