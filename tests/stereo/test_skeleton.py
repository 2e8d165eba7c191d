"""Thinning, junction removal and short-shoot removal on hand-made images and skeletons."""

from __future__ import annotations

import numpy as np

from prunevis.stereo.skeleton import (
    centre_line,
    free_ends,
    neighbour_count,
    order_pieces,
    remove_junctions,
    remove_short_shoots,
)


def _cross(n: int = 41) -> np.ndarray:
    sk = np.zeros((n, n), bool)
    sk[n // 2, 2:-2] = True
    sk[2:-2, n // 2] = True
    return sk


def test_cross_junction_is_removed_and_leaves_four_pieces() -> None:
    sk = _cross()
    split, count = remove_junctions(sk)
    # the centre and its four neighbours all have more than two neighbours
    assert count == 5 and not split[19:22, 19:22].any()
    pieces = order_pieces(split, np.full(sk.shape, 2.0))
    assert len(pieces) == 4
    assert sorted(len(p.pixels) for p in pieces) == [17, 17, 17, 17]
    for p in pieces:  # ordered: consecutive pixels are 8-neighbours
        step = np.abs(np.diff(p.pixels, axis=0)).max(axis=1)
        assert (step == 1).all()
        assert abs(p.length_px - (len(p.pixels) - 1)) < 1e-9


def test_thinned_diagonal_band_has_no_false_junctions() -> None:
    rows, cols = np.mgrid[0:120, 0:120]
    band = np.abs(rows - 0.4 * cols - 20) < 4  # a band at a slant: staircase centre line
    sk, edt = centre_line(band)
    counts = neighbour_count(sk)[sk]
    assert counts.max() <= 2
    assert (counts == 1).sum() == 2  # one line, two ends
    assert edt.max() >= 3.0


def test_short_shoot_is_removed_interior_piece_is_kept() -> None:
    sk = np.zeros((50, 120), bool)
    sk[20, 5:115] = True  # a long branch
    sk[14:20, 60] = True  # a 6-pixel shoot on it
    sk[21:45, 30] = True  # a long side branch
    split, count = remove_junctions(sk)
    assert count == 8  # each T leaves four pixels with three or more neighbours
    edt = np.full(sk.shape, 3.5)  # radius 3 px everywhere
    pieces = order_pieces(split, edt)
    free = free_ends(pieces, sk, split)
    kept, cut = remove_short_shoots(pieces, 4.0, free)
    lengths = sorted(len(p.pixels) for p in kept)
    assert sorted(len(p.pixels) for p in pieces) == [5, 23, 24, 27, 53]
    assert cut == 1 and lengths == [23, 24, 27, 53]
    # the 27-pixel piece between the two junctions has two junction ends
    middle = next(i for i, p in enumerate(pieces) if len(p.pixels) == 27)
    assert not free[middle].any() and free.sum() == 4
    # with a threshold larger than every piece only the interior piece survives
    kept, cut = remove_short_shoots(pieces, 100.0, free)
    assert [len(p.pixels) for p in kept] == [27] and cut == 4
    # without end information every piece is judged
    assert remove_short_shoots(pieces, 100.0)[1] == 5


def test_order_pieces_handles_a_loop_and_an_empty_image() -> None:
    assert order_pieces(np.zeros((5, 5), bool), np.zeros((5, 5))) == []
    ring = np.zeros((30, 30), bool)
    rr, cc = np.mgrid[0:30, 0:30]
    ring[np.abs(np.hypot(rr - 15, cc - 15) - 10) < 0.5] = True
    sk, _ = centre_line(ring)
    pieces = order_pieces(sk, np.ones(sk.shape))
    assert len(pieces) == 1 and len(pieces[0].pixels) > 20


def test_thin_line_is_scikit_images_thin():
    from scipy import ndimage
    from skimage.morphology import skeletonize, thin

    from prunevis.stereo.skeleton import thin_line

    rng = np.random.default_rng(5)
    for _ in range(10):
        blobs = ndimage.binary_dilation(rng.random((90, 110)) < 0.02, iterations=int(rng.integers(1, 5)))
        blobs[0, :] = blobs[:, -1] = True  # shapes on the image's edge
        for image in (blobs, skeletonize(blobs)):
            assert np.array_equal(thin_line(image), thin(image))
    assert not thin_line(np.zeros((4, 5), bool)).any()


def test_free_ends_are_the_ends_two_steps_or_more_from_a_removed_pixel():
    from scipy import ndimage
    from skimage.morphology import skeletonize

    rng = np.random.default_rng(6)
    blobs = ndimage.binary_dilation(rng.random((120, 140)) < 0.01, iterations=3)
    skeleton = skeletonize(blobs)
    split, _ = remove_junctions(skeleton)
    pieces = order_pieces(split, np.full(skeleton.shape, 2.0))
    near = ndimage.binary_dilation(skeleton & ~split, structure=np.ones((3, 3), bool), iterations=2)
    ends = np.array([[p.pixels[0], p.pixels[-1]] for p in pieces])
    assert len(pieces) > 5
    assert np.array_equal(free_ends(pieces, skeleton, split), ~near[ends[..., 0], ends[..., 1]])
