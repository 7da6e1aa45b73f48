"""Oriented edges (thesis 3.4) and the similarity / matching waves (thesis 4.3.2)."""

from __future__ import annotations

import numpy as np
import pytest

from _scenes import INCH, camera_pose, draw_quads, outlet_pose, thesis_camera
from bpcsp.features import OrientedEdges, edges_from_projection, extract_oriented_edges
from bpcsp.features._matching import WAVE1, Tolerances, match_fitted, match_wave1, similarity
from bpcsp.model import ObjectModel


@pytest.mark.parametrize("angle, distance, seed", [(0, 1.5, 0), (30, 1.2, 1), (-40, 1.0, 2)])
def test_rectangle_edges_match_projection(angle, distance, seed):
    """A filled rectangle at a known projection, noise sigma = 2: four edges within
    1.5 px and 1.5 degrees of the projected model edges."""
    cam, cib = thesis_camera(), camera_pose()
    model = ObjectModel.load("outlet_cover")
    gt = outlet_pose(distance, angle, cib)
    img = draw_quads(cam, cib, [(gt, (3 * INCH, 4.75 * INCH), 60)], background=190,
                     noise=2.0, seed=seed)
    uv = cam.project(model.points, cib.inverse().compose(gt))
    truth = edges_from_projection(uv[None], model.edges, cam.width)
    found = extract_oriented_edges(img)
    assert len(found) >= 4
    for k in range(4):
        d = np.hypot(found.x - truth.x[k], found.y - truth.y[k]) * cam.width
        j = int(np.argmin(d))
        da = np.degrees(abs(np.angle(np.exp(2j * (found.angle[j] - truth.angle[k])))) / 2)
        # both endpoints within 1.5 px of the model edge's line and ends
        assert d[j] < 1.5, (k, d[j])
        assert da < 1.5, (k, da)
        assert abs(found.lengths_px[j] - truth.lengths_px[k]) < 3.0


def test_feature_set_is_struct_of_arrays_normalised_by_width():
    f = OrientedEdges(np.array([[0.0, 0.0], [10.0, 10.0]]), np.array([[64.0, 0.0], [10.0, 74.0]]),
                      np.array([0, 1]), 640)
    np.testing.assert_allclose(f.x, [32 / 640, 10 / 640])
    np.testing.assert_allclose(f.length, [0.1, 0.1])
    np.testing.assert_allclose(f.angle, [0.0, np.pi / 2])
    assert f.model_edge.tolist() == [-1, -1]


def test_angle_is_modulo_pi():
    f = OrientedEdges(np.array([[10.0, 0.0]]), np.array([[0.0, 0.0]]), np.array([0]), 100)
    assert f.angle[0] == pytest.approx(0.0)


def test_thesis_similarity_examples():
    """Thesis 4.3.2: 800 px image, 20 px apart, 50% longer, 36 degrees apart."""
    w = 800.0
    full = Tolerances(position=1.0, length=1.0, angle_deg=90.0)
    s, ok = similarity(0.5, 0.5, 0.1, 0.0, 0.5 + 20 / w, 0.5, 0.15, np.radians(36), full)
    assert ok and s == pytest.approx(1 - (0.025 + 0.5 + 0.4) / 3) and round(float(s), 2) == 0.69
    tol = Tolerances(position=0.1, length=0.8, angle_deg=45.0)
    s, ok = similarity(0.5, 0.5, 0.1, 0.0, 0.5 + 20 / w, 0.5, 0.15, np.radians(36), tol)
    assert ok and s == pytest.approx(1 - (0.25 + 0.625 + 0.8) / 3) and round(float(s), 2) == 0.44
    # modular: 179 deg and 1 deg are 2 deg apart
    s, ok = similarity(0, 0, 0.1, np.radians(179), 0, 0, 0.1, np.radians(1), WAVE1)
    assert ok and s == pytest.approx(1 - (2 / 10) / 3)


def test_wave1_with_angle_bins_equals_brute_force():
    rng = np.random.default_rng(5)

    def rand(n):
        p1 = rng.uniform(0, 640, (n, 2))
        ang = rng.uniform(0, np.pi, n)
        length = rng.uniform(5, 60, n)
        return OrientedEdges(p1, p1 + np.c_[np.cos(ang), np.sin(ang)] * length[:, None],
                             np.arange(n) // 4, 640)

    bp, im = rand(800), rand(90)
    m = match_wave1(bp, im, max_per_feature=None)
    s, ok = similarity(bp.x[:, None], bp.y[:, None], bp.length[:, None], bp.angle[:, None],
                       im.x[None], im.y[None], im.length[None], im.angle[None], WAVE1)
    rows, cols = np.nonzero(ok)
    assert set(zip(m.bp.tolist(), m.image.tolist())) == set(zip(rows.tolist(), cols.tolist()))
    # wave 1 computes in float32
    np.testing.assert_allclose(np.sort(m.similarity), np.sort(s[ok]), atol=1e-6)
    top = match_wave1(bp, im, max_per_feature=3)
    assert len(top.bp) > 50 and np.bincount(top.bp, minlength=len(bp)).max() <= 3
    # ordered by bp_feature, best first within one; the k kept are the k best
    assert np.all(np.diff(top.bp) >= 0)
    same = np.diff(top.bp) == 0
    assert np.all(np.diff(top.similarity)[same] <= 0)
    for b in np.unique(top.bp)[:50]:
        best = np.sort(np.where(ok[b], s[b], -np.inf))[::-1][:3]
        np.testing.assert_allclose(top.similarity[top.bp == b], best[np.isfinite(best)],
                                   atol=1e-6)


def test_wave2_finds_the_exact_feature_and_rejects_offsets():
    im = OrientedEdges(np.array([[100.0, 100.0], [300.0, 100.0]]),
                       np.array([[100.0, 140.0], [340.0, 100.0]]), np.array([0, 0]), 640)
    best, sim = match_fitted(im.x, im.y, im.length, im.angle, im)
    assert best.tolist() == [0, 1] and np.allclose(sim, 1.0)
    best, _ = match_fitted(im.x + 8 / 640, im.y, im.length, im.angle, im)  # 8 px > 5 px
    assert best.tolist() == [-1, -1]
