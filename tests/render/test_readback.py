"""readback.top_down: GL's bottom-up rows to the API's top-down arrays, against numpy's flip."""

import numpy as np
import pytest

from sjena.render.readback import top_down


@pytest.mark.parametrize("shape,dtype", [((5, 7, 3), np.uint8), ((4, 9, 3), np.float32),
                                         ((6, 3, 1), np.float32), ((1, 1, 3), np.uint8)])
def test_top_down_reverses_rows_into_a_new_contiguous_array(shape, dtype):
    img = np.random.default_rng(1).uniform(0, 255, shape).astype(dtype)
    out = top_down(img)
    want = np.flipud(img) if shape[2] == 3 else np.flipud(img)[:, :, 0]
    assert out.shape == want.shape and out.dtype == img.dtype
    assert np.array_equal(out, want)
    assert out.flags.c_contiguous and out.flags.owndata and out.flags.writeable
    out[...] = 0  # a copy: the source is untouched
    assert img.any()
