"""The colour retry's compiled channels (bpcsp.detectors._colour_kernels.chroma_pair)
against their oracle, chroma_channels' numpy passes: the same pixels, bit for bit, on
random colours with random axes, centres and gains (values clipped at 0 and 255 and
rint's halves included), on a synthesized room frame, and on 4-channel and 16-bit
frames as chroma_channels scales them."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.detectors import _colour_boundary as cb
from bpcsp.detectors import _colour_kernels as ck


def _both(image, y0, y1, gain):
    old = ck.USE_KERNEL
    try:
        ck.USE_KERNEL = False
        ref = cb.chroma_channels(image, y0, y1, gain, min_eta=0.0, min_layered=0.0)
        ck.USE_KERNEL = True
        got = cb.chroma_channels(image, y0, y1, gain, min_eta=0.0, min_layered=0.0)
    finally:
        ck.USE_KERNEL = old
    return got, ref


@pytest.mark.parametrize("seed", range(6))
def test_kernel_equals_numpy_channels(seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(20, 90)), int(rng.integers(16, 120))
    img = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    y0 = int(rng.integers(0, h - 17))
    y1 = int(rng.integers(y0 + 17, h + 1))
    got, ref = _both(img, y0, y1, float(rng.uniform(0.5, 4.0)))
    assert len(ref) == 2 and len(got) == 2
    for g, r in zip(got, ref):
        assert g.dtype == np.uint8 and g.shape == (h, w)
        np.testing.assert_array_equal(g, r)
    # the kernel's channels differ from the gray in the band (the test can fail)
    assert (got[0] != got[1]).any()


def test_kernel_direct_half_and_clip():
    """chroma_pair's own values on pixels built to land on rint's halves and past the
    clip limits, against the numpy expression it replaces."""
    rng = np.random.default_rng(7)
    bgr = rng.integers(0, 256, (64, 64, 3)).astype(np.uint8)
    bgr[0, :8] = [[0, 0, 0], [255, 255, 255], [0, 128, 255], [255, 0, 0]] * 2
    gray = rng.integers(0, 256, (64, 64)).astype(np.uint8)
    for c0, c1, a0, a1, gain in ((0.5, -0.5, 1.0, 0.0, 1.0), (3.25, -7.5, 0.6, 0.8, 2.5),
                                 (0.0, 0.0, -0.70710678, 0.70710678, 7.0)):
        p = np.empty_like(gray)
        m = np.empty_like(gray)
        ck.chroma_pair(bgr, gray, c0, c1, a0, a1, gain, p, m)
        f = bgr.astype(np.float32)
        y = gray.astype(np.float32)
        centre, axis = np.array([c0, c1]), np.array([a0, a1])
        c = gain * (((f[..., 2] - y) - centre[0]) * axis[0] + ((f[..., 0] - y) - centre[1])
                    * axis[1])
        for out, sign in ((p, 1.0), (m, -1.0)):
            np.testing.assert_array_equal(
                out, np.clip(np.rint(y + sign * c), 0, 255).astype(np.uint8))


@pytest.mark.parametrize("scenario", ["wall-samecolour", "room-furniture"])
def test_rendered_frames_and_other_formats(scenario):
    """A rendered frame's band, as 8-bit BGR, BGRA and 16-bit: the same channels."""
    from bpcsp.synth import make_scene, render_scene

    img = np.asarray(render_scene(make_scene(scenario, 45, 1.5, 0, seed=3))[0])
    assert img.ndim == 3
    h = img.shape[0]
    y0, y1 = h // 3, h
    for frame in (img, np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], 2),
                  img.astype(np.uint16) * 257):
        got, ref = _both(frame, y0, y1, 1.0)
        assert len(got) == 2
        for g, r in zip(got, ref):
            np.testing.assert_array_equal(g, r)
