"""Bad input to the figure helpers (sjena.render.figures): one InputError naming the argument,
never a raw numpy or PIL error."""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.render.figures import side_by_side


def _rgb(h=12, w=16):
    return np.arange(h * w * 3, dtype=np.uint8).reshape(h, w, 3)


def test_side_by_side_checks_its_arguments():
    a, b = _rgb(10, 8), _rgb(14, 6)
    cases = [
        (([], []), "images: expected at least one image"),
        (("x", ["a"]), "images: expected a list"),
        (([a.astype(float) / 255], ["a"]), r"images\[0\]: expected an \(H, W, 3\) uint8"),
        (([a, a[..., 0]], ["a", "b"]), r"images\[1\]"),
        (([a, np.zeros((0, 4, 3), np.uint8)], ["a", "b"]), r"images\[1\]: is empty"),
        (([a, b], ["a"]), r"labels: expected one per image \(2\), got 1"),
        (([a], "a"), "labels: expected a list"),
        (([a], [5]), r"labels\[0\]: expected a string"),
        (([a], ["two\nlines"]), r"labels\[0\]: expected one line"),
    ]
    for (images, labels), needle in cases:
        with pytest.raises(InputError, match=needle):
            side_by_side(images, labels)
    for gap in (1.5, -5, True, 10 ** 6):
        with pytest.raises(InputError, match="gap"):
            side_by_side([a], ["a"], gap=gap)
    for bg in ("zz", (255, 255), (0, 0, 300), (0.5, 0, 0), None):
        with pytest.raises(InputError, match="background"):
            side_by_side([a], ["a"], background=bg)
    fig = side_by_side([a, b], ("a", "b"), gap=0, background=[0, 0, 0])
    assert fig.dtype == np.uint8 and fig.shape[1] == 14 and fig.shape[2] == 3
