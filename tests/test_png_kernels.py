"""The compiled PNG row filters + gray (bpcsp.io._png_kernels) against their oracle, the
numpy unfilter then ``cv2.cvtColor(RGB2GRAY)``: the same pixels on random colours, every
filter the kernel takes (None, Sub, Up, mixed), the refusal of Average / Paeth, and the
synth frames read through decode_png."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from test_png_fast import _encode

from bpcsp.io import _png
from bpcsp.io._png_kernels import unfilter_gray


def _oracle(data: bytes) -> np.ndarray | None:
    old = _png.USE_KERNEL
    try:
        _png.USE_KERNEL = False
        return _png.decode_png(data, gray=True)
    finally:
        _png.USE_KERNEL = old


@pytest.mark.parametrize("filters", [(0,), (1,), (2,), (1, 2), (2, 0, 1), (0, 2, 2, 1)])
@pytest.mark.parametrize("seed", [0, 1])
def test_kernel_equals_unfilter_and_cvtcolor(filters, seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(1, 40)), int(rng.integers(1, 90))
    rgb = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    data = _encode(rgb, filters)
    got = _png.decode_png(data, gray=True)
    ref = _oracle(data)
    assert got is not None and ref is not None
    assert got.dtype == np.uint8 and got.shape == (h, w)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(got, cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))


def test_gray_formula_on_many_colours():
    # the fixed-point luma against cv2 on 2^20 random colours (raw rows, filter None)
    rng = np.random.default_rng(7)
    rgb = rng.integers(0, 256, (1024, 1024, 3)).astype(np.uint8)
    raw = np.concatenate([np.zeros((1024, 1), np.uint8), rgb.reshape(1024, -1)], 1)
    np.testing.assert_array_equal(unfilter_gray(raw, 1024, 1024),
                                  cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))


@pytest.mark.parametrize("bad", [3, 4])
def test_average_and_paeth_are_refused(bad):
    rgb = np.random.default_rng(3).integers(0, 256, (6, 5, 3)).astype(np.uint8)
    raw = np.concatenate([np.ones((6, 1), np.uint8), rgb.reshape(6, -1)], 1)
    raw[4, 0] = bad
    assert unfilter_gray(raw, 6, 5) is None


def test_synth_frame(tmp_path):
    """A bpcsp synth frame (Sub on every row) read to gray: the oracle's pixels."""
    import json

    from bpcsp.synth import write_dataset

    manifest = write_dataset(tmp_path, seed=1, scenarios=("decoy",), angles=(0.0,),
                             distances=(2.0,), per_position=1, progress=False)
    line = json.loads(manifest.read_text().splitlines()[0])
    data = (tmp_path / line["image"]).read_bytes()
    got = _png.decode_png(data, gray=True)
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert got is not None
    np.testing.assert_array_equal(got, _oracle(data))
    np.testing.assert_array_equal(got, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))


def _oracle_bgr(data: bytes) -> np.ndarray | None:
    old = _png.USE_KERNEL
    try:
        _png.USE_KERNEL = False
        return _png.decode_png(data)
    finally:
        _png.USE_KERNEL = old


@pytest.mark.parametrize("filters", [(0,), (1,), (2,), (1, 2), (2, 0, 1), (0, 2, 2, 1)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bgr_kernel_equals_numpy_unfilter(filters, seed):
    """The colour frame from the compiled pass: numpy's unfilter and channel flip, and
    the colours encoded, bit for bit, C-contiguous."""
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(1, 40)), int(rng.integers(1, 90))
    rgb = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    data = _encode(rgb, filters)
    got = _png.decode_png(data)
    assert got is not None and got.dtype == np.uint8 and got.shape == (h, w, 3)
    assert got.flags.c_contiguous
    np.testing.assert_array_equal(got, _oracle_bgr(data))
    np.testing.assert_array_equal(got, rgb[:, :, ::-1])
    np.testing.assert_array_equal(got, cv2.imdecode(np.frombuffer(data, np.uint8),
                                                    cv2.IMREAD_UNCHANGED))


@pytest.mark.parametrize("bad", [3, 4])
def test_bgr_kernel_refuses_average_and_paeth(bad):
    from bpcsp.io._png_kernels import unfilter_bgr

    rgb = np.random.default_rng(4).integers(0, 256, (6, 5, 3)).astype(np.uint8)
    raw = np.concatenate([np.ones((6, 1), np.uint8), rgb.reshape(6, -1)], 1)
    raw[2, 0] = bad
    assert unfilter_bgr(raw, 6, 5) is None
