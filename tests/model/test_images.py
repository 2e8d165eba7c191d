"""The one PNG encoder: every kind it writes reads back bit for bit (16-bit depth included); others refused."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from prunevis.errors import TreeFormatError
from prunevis.model.images import encode_png, read_image

KINDS = [((0,), np.uint8), ((3,), np.uint8), ((4,), np.uint8), ((0,), np.uint16)]


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(KINDS), h=st.integers(1, 40), w=st.integers(1, 40), level=st.integers(0, 9),
       data=st.data())
def test_every_kind_reads_back_exactly(tmp_path_factory, kind, h, w, level, data):
    (channels,), dtype = kind
    shape = (h, w) if channels == 0 else (h, w, channels)
    image = data.draw(arrays(dtype, shape))
    path = tmp_path_factory.mktemp("png") / "a.png"
    path.write_bytes(encode_png(image, compress_level=level))
    back = read_image(path)
    assert back.shape == image.shape and np.array_equal(back.astype(np.int64), image.astype(np.int64))


def test_depth_in_millimetres_keeps_all_sixteen_bits(tmp_path):
    depth = np.arange(65536, dtype=np.uint16).reshape(256, 256)  # every value once, 0 (no return) to 65535
    for order in ("<u2", ">u2"):
        path = tmp_path / f"depth{order[0]}.png"
        path.write_bytes(encode_png(depth.astype(order)))
        back = read_image(path)
        assert back.dtype == np.uint16 and np.array_equal(back, depth)
        assert path.read_bytes()[24:26] == b"\x10\x00"  # IHDR: bit depth 16, colour type 0 (grey)


@pytest.mark.parametrize("image", [np.zeros((4, 4), np.float32), np.zeros((4, 4, 2), np.uint8),
                                   np.zeros((4, 4, 3), np.uint16), np.zeros((4,), np.uint8),
                                   np.zeros((0, 4, 3), np.uint8), np.zeros((4, 4), np.int32)])
def test_other_images_are_refused_not_cast(image):
    with pytest.raises(ValueError, match="cannot write"):
        encode_png(image)


def test_a_truncated_png_is_a_format_error_naming_the_file(tmp_path):
    path = tmp_path / "cut.png"
    path.write_bytes(encode_png(np.full((30, 30, 3), 200, np.uint8))[:60])
    with pytest.raises(TreeFormatError, match="cut.png"):
        read_image(path)
