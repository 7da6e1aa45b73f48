"""The upright-pose manifold: projection Jacobian, batched refinement, outline coverage."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _scenes import INCH, camera_pose, draw_quads, outlet_pose, thesis_camera
from bpcsp.engine._manifold import (params_from_poses, params_from_similarity, project_params,
                                    project_params_jac, refine_on_edges, refine_on_edges_batch,
                                    poses_from_params, slide_to_height, solve_upright)
from bpcsp.engine._coverage import outline_coverage as _edge_score
from bpcsp.engine._coverage import outline_coverages as _edge_scores
from bpcsp.features import OrientedEdges, extract_oriented_edges
from bpcsp.geometry import PoseArray
from bpcsp.model import ObjectModel

MODEL = ObjectModel.load("outlet_cover")
CAM = thesis_camera()
CIB = camera_pose()


@settings(max_examples=40, deadline=None)
@given(x=st.floats(1.0, 3.0), y=st.floats(-0.8, 0.8), z=st.floats(0.1, 0.6),
       yaw=st.floats(np.pi - 1.2, np.pi + 1.2))
def test_projection_jacobian_matches_central_differences(x, y, z, yaw):
    theta = np.array([[x, y, z, yaw]])
    uv, jac = project_params_jac(CAM, CIB, MODEL.points, theta)
    assert np.allclose(uv, project_params(CAM, CIB, MODEL.points, theta))
    eps = 1e-6
    num = np.stack([(project_params(CAM, CIB, MODEL.points, theta + eps * e)
                     - project_params(CAM, CIB, MODEL.points, theta - eps * e)) / (2 * eps)
                    for e in np.eye(4)], -1)
    assert np.allclose(jac, num, rtol=1e-5, atol=1e-4)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(1.0, 3.0), y=st.floats(-0.8, 0.8), z=st.floats(0.1, 0.6),
       yaw=st.floats(np.pi - 1.0, np.pi + 1.0), scale=st.floats(0.8, 1.25),
       du=st.floats(-40, 40), dv=st.floats(-40, 40))
def test_similarity_start_reproduces_the_2d_fit(x, y, z, yaw, scale, du, dv):
    """A back-projection scaled and shifted in 2-D, turned back into 3-D: the centroid
    lands on its fitted pixel at depth z / scale, and the outline is close enough to
    the fitted one that solve_upright converges to it in a few iterations."""
    theta = np.array([[x, y, z, yaw]])
    uv = project_params(CAM, CIB, MODEL.points, theta)
    shift = np.array([[du, dv]])
    start = params_from_similarity(CAM, CIB, MODEL.points, theta, np.array([scale]), shift)
    cen = MODEL.points.mean(0)[None]
    assert np.allclose(project_params(CAM, CIB, cen, start)[0, 0],
                       scale * project_params(CAM, CIB, cen, theta)[0, 0] + shift[0], atol=1e-6)
    def depth(th):
        return (CIB.inverse().compose(poses_from_params(th)).xyz)[0, 2]

    assert depth(start) == pytest.approx(depth(theta) / scale, rel=2e-2)
    # the identity fit is the back-projection itself
    same = params_from_similarity(CAM, CIB, MODEL.points, theta, np.ones(1), np.zeros((1, 2)))
    assert np.allclose(same, theta, atol=1e-9)
    # from there, the fitted outline (a similarity of a projection, not always an
    # upright projection itself) is fitted in a few iterations as well as in many
    target = scale * uv + shift[:, None, :]
    # (over 3000 random cases the gap after 6 iterations stayed below 0.1 px)
    _, rms6 = solve_upright(CAM, CIB, MODEL.points, target, start, iterations=6)
    _, rms40 = solve_upright(CAM, CIB, MODEL.points, target, start, iterations=40)
    assert rms6[0] <= rms40[0] + 0.15


@settings(max_examples=40, deadline=None)
@given(x=st.floats(1.0, 3.0), y=st.floats(-0.8, 0.8), z=st.floats(0.1, 0.6),
       yaw=st.floats(0, 2 * np.pi), z_new=st.floats(0.2, 0.4))
def test_slide_to_height_keeps_the_viewing_ray(x, y, z, yaw, z_new):
    theta = np.array([[x, y, z, yaw]])
    out = slide_to_height(CIB, MODEL.points, theta, z_new)
    assert out[0, 2] == pytest.approx(z_new)
    assert out[0, 3] == theta[0, 3]
    cen = MODEL.points.mean(0)[None]
    u0, u1 = (project_params(CAM, CIB, cen, th)[0, 0] for th in (theta, out))
    if not np.allclose(out[0, :2], theta[0, :2]):          # slid, not set
        assert np.allclose(u0, u1, atol=1e-6)


@pytest.fixture(scope="module")
def scene():
    gt = outlet_pose(1.5, 30.0, CIB)
    img = draw_quads(CAM, CIB, [(gt, (3 * INCH, 4.75 * INCH), 60)], background=200, seed=3)
    return gt, extract_oriented_edges(img)


def test_batched_refinement_equals_one_at_a_time(scene):
    gt, imf = scene
    th_gt = params_from_poses(PoseArray.from_poses([gt]))[0]
    # starts a few pixels off, as a wave-2 fit leaves them
    starts = th_gt + np.array([[0.01, -0.005, 0.0, 0.03], [-0.01, 0.005, 0.0, -0.04],
                               [0.008, 0.004, 0.0, 0.0]])
    batch, infos = refine_on_edges_batch(CAM, CIB, MODEL.points, MODEL.edges, starts,
                                         imf.p1, imf.p2)
    for k, s in enumerate(starts):
        one, info = refine_on_edges(CAM, CIB, MODEL.points, MODEL.edges, s, imf.p1, imf.p2)
        assert np.allclose(batch[k], one, atol=1e-9)
        assert info["n_segments"] == infos[k]["n_segments"]
        # and the refinement lands on the rendered cover
        assert np.linalg.norm(one[:2] - th_gt[:2]) < 0.01
        assert abs(one[3] - th_gt[3]) < np.radians(2)


def test_batched_coverage_equals_one_at_a_time(scene):
    gt, imf = scene
    uv = CAM.project(MODEL.points, CIB.inverse().compose(gt))
    rng = np.random.default_rng(1)
    outlines = uv[None] + rng.normal(0, 1.5, (12, 4, 2))
    outlines[3] = np.nan                                   # a candidate behind the camera
    scores, supports, covers = _edge_scores(outlines, MODEL.edges, imf, max_dist_px=2.5)
    for k, o in enumerate(outlines):
        sc, sup, cov = _edge_score(o, MODEL.edges, imf, max_dist_px=2.5)
        assert scores[k] == pytest.approx(sc)
        assert np.array_equal(supports[k], sup)
        assert np.allclose(covers[k], cov)
    assert scores[3] == 0.0
    # the true outline of an unoccluded cover is covered on every edge
    sc, _, cov = _edge_score(uv, MODEL.edges, imf, max_dist_px=2.5)
    assert np.all(cov > 0.8) and sc > 0.8


def test_coverage_counts_overlapping_segments_once():
    # a 100 px edge covered by [0, 60] and [40, 90]: 90% seen, not 110%
    uv = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 50.0], [0.0, 50.0]])
    p1 = np.array([[0.0, 0.5], [40.0, -0.5]])
    p2 = np.array([[60.0, 0.5], [90.0, -0.5]])
    imf = OrientedEdges(p1, p2, np.zeros(2, int), 640.0)
    sc, sup, cov = _edge_score(uv, np.array([[0, 1], [1, 2], [2, 3], [3, 0]]), imf)
    assert cov[0] == pytest.approx(0.9)
    assert np.all(cov[1:] == 0)
    assert sc == pytest.approx(0.9 / 4)
    assert list(sup) == [0, 1]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), n=st.integers(1, 60), m=st.integers(1, 40))
def test_fit_clusters_are_the_components_of_the_shared_feature_graph(seed, n, m):
    """Fits linked by a shared image feature: the same partition as scipy's connected
    components, each labelled by its smallest fit index."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from bpcsp.engine._clustering import shared_feature_components as _shared_feature_components

    rng = np.random.default_rng(seed)
    best = rng.integers(-1, m, size=(n, 4))
    lab = _shared_feature_components(best)
    rows, cols = np.nonzero(best >= 0)
    g = coo_matrix((np.ones(len(rows)), (rows, best[rows, cols] + n)), shape=(n + m, n + m))
    _, ref = connected_components(g, directed=False)
    ref = ref[:n]
    for c in np.unique(ref):
        members = np.flatnonzero(ref == c)
        assert np.all(lab[members] == members.min())
    assert len(np.unique(lab)) == len(np.unique(ref))
