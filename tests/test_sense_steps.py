"""Each step of sense() on its own, against exact ground truth (thesis 4.3, steps 3-7).

The fixtures prime the outlet model on the thesis disc and build image features as an
exactly known 2-D similarity of one back-projection, so every step's output has a known
right answer.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from _scenes import camera_pose, outlet_pose, thesis_camera
from bpcsp.constraints import Ontology, SceneGraph
from bpcsp.engine import NoValidator, SenseParams, Validator, prime, thesis_pose_samples
from bpcsp.engine._clustering import cluster_step, shared_feature_components, yaw_alternatives
from bpcsp.engine._fits import Fits, first_order_fits, match_pairs, pair_fits, wave2
from bpcsp.engine._pose_step import fit_poses, poses_upright, validate
from bpcsp.engine._refine_step import final_verdicts, make_detection, nms
from bpcsp.features import OrientedEdges
from bpcsp.features._matching import match_wave1
from bpcsp.geometry import Pose
from bpcsp.model import ObjectModel


class _Timer:
    def lap(self, name):
        pass


@functools.lru_cache(maxsize=1)
def _primed():
    cam, cib = thesis_camera(), camera_pose()
    model = ObjectModel.load("outlet_cover")
    return prime(model, cam, cib, thesis_pose_samples(cib))


@pytest.fixture(scope="module")
def primed():
    return _primed()


def _moved(primed, k, scale, shift):
    """Image features: back-projection k scaled about its own centre and shifted (image
    widths), exactly; returns them and the similarity (scale, tx, ty) about the image
    origin that a fit must recover."""
    bp = primed.bp_features
    sel = bp.owner == k
    width = float(primed.camera.width)
    centre = primed.uv[k].mean(0)
    move = lambda p: scale * (p - centre) + centre + np.asarray(shift) * width  # noqa: E731
    imf = OrientedEdges(move(bp.p1[sel]), move(bp.p2[sel]), np.zeros(int(sel.sum()), int),
                        width)
    t = (1 - scale) * centre / width + np.asarray(shift)
    return imf, (scale, t[0], t[1])


def test_second_order_pairs_examine_L_N_minus_1():
    # one back-projection, 4 model edges with N = 10 matches each: L*N - 1 pairs examined
    owner = np.zeros(40, int)
    edge = np.repeat(np.arange(4), 10)
    sim = np.random.default_rng(0).random(40)
    a, b, examined = match_pairs(owner, edge, sim, "second-order")
    assert examined == 39
    assert np.all(edge[a] != edge[b])
    assert np.all(sim[a] >= sim[b])                   # neighbours in best-first order
    _, _, ex_all = match_pairs(owner, edge, sim, "exhaustive")
    assert ex_all == 6 * 10 * 10                      # C(4, 2) * N^2


@given(st.floats(0.97, 1.03), st.floats(0.0, 2 * np.pi), st.floats(0.015, 0.04),
       st.integers(0, 109))
def test_pair_fits_recover_a_known_similarity(scale, direction, shift, k):
    # a fit pairs matches whose translations agree in direction (the thesis's angle
    # filter), so the similarity is mostly a shift, the scale a few percent
    primed = _primed()
    sx, sy = shift * np.cos(direction), shift * np.sin(direction)
    imf, (scale, sx, sy) = _moved(primed, k, scale, (sx, sy))
    m = match_wave1(primed.bp_features, imf, SenseParams().wave1, max_per_feature=10)
    counts = {}
    fits = pair_fits(primed.bp_features, imf, m, SenseParams(), counts, primed.camera.width,
                     _Timer())
    mine = fits.owner == k
    assert mine.any()
    # among the fits of back-projection k, one is the similarity that made the features
    err = np.abs(fits.scale[mine] - scale) + np.abs(fits.tx[mine] - sx) + \
        np.abs(fits.ty[mine] - sy)
    assert err.min() < 1e-6


def test_wave2_keeps_the_exact_fit_matches_every_edge_and_drops_duplicates(primed):
    k = 40
    imf, (scale, tx, ty) = _moved(primed, k, 1.1, (0.01, -0.02))
    exact = Fits(np.array([k, k, 3]), np.array([scale, scale, 0.3]),
                 np.array([tx, tx, 0.4]), np.array([ty, ty, 0.4]))
    out = wave2(primed, imf, exact, SenseParams())
    assert len(out) == 1                              # the duplicate and the stray fit go
    assert out.owner[0] == k and out.strength[0] == pytest.approx(1.0)
    assert sorted(out.best[0]) == [0, 1, 2, 3]


def test_first_order_fits_are_translations(primed):
    k = 12
    imf, _ = _moved(primed, k, 1.0, (0.02, 0.01))
    m = match_wave1(primed.bp_features, imf, SenseParams().wave1, max_per_feature=10)
    fits = first_order_fits(primed.bp_features, imf, m)
    assert len(fits) == len(m) and np.all(fits.scale == 1.0)
    mine = fits.owner == k
    assert np.min(np.hypot(fits.tx[mine] - 0.02, fits.ty[mine] - 0.01)) < 1e-9


@pytest.mark.parametrize("angle", [0.0, 30.0, 60.0])
def test_upright_pose_of_an_exact_outline_is_the_pose(primed, angle):
    cam, cib, model = primed.camera, primed.camera_in_base, primed.model
    gt = outlet_pose(1.4, angle, cib)
    uv = cam.project(model.points, cib.inverse().compose(gt))
    # the nearest back-projection, moved onto the outline by a 2-D similarity
    k = int(np.argmin(np.linalg.norm(primed.uv.mean(1) - uv.mean(0), axis=1)))
    fits = Fits(np.array([k]), np.array([1.0]), np.array([0.0]), np.array([0.0]))
    fp = poses_upright(primed, fits, uv[None], SenseParams(), 12 * 0.0254, 0.0254)
    got = Pose.from_euler(fp.theta[0, :3], yaw=fp.theta[0, 3])
    assert got.distance_to(gt) < 1e-4
    assert np.degrees(got.angle_to(gt)) < 0.05
    assert fp.shape_ok[0]


def test_validation_rejects_the_wrong_height_and_names_it(primed):
    cam, cib, model = primed.camera, primed.camera_in_base, primed.model
    onto = Ontology.load()
    ps = SceneGraph(onto, cam, cib).pose_space("outlet")
    assert isinstance(ps, Validator)
    poses = [outlet_pose(1.4, 0.0, cib), outlet_pose(1.4, 0.0, cib, height=0.6)]
    uv = np.stack([cam.project(model.points, cib.inverse().compose(p)) for p in poses])
    k = 50
    fits = Fits(np.array([k, k]), np.ones(2), np.zeros(2), np.zeros(2))
    fp = fit_poses(primed, fits, uv, SenseParams(), None, ps.nominal_height, ps.height_tol)
    fp, chk, valid = validate(primed, fp, SenseParams(), ps)
    assert valid.tolist() == [True, False]
    assert "height_above" in chk.reason(1)


def test_clusters_are_fits_sharing_an_image_feature():
    best = np.array([[0, 1, -1, -1], [1, 2, -1, -1], [5, 6, -1, -1], [7, 8, -1, -1]])
    strength = np.array([0.5, 0.9, 0.8, 0.3])
    lab = shared_feature_components(best)
    assert lab.tolist() == [0, 0, 2, 3]
    valid = np.array([True, True, True, False])
    winners, rejected, members = cluster_step(best, strength, valid)
    assert winners == [1, 2] and rejected == [3]
    assert sorted(members[1].tolist()) == [0, 1]
    # the thesis's order: one cluster per component whatever the verdicts
    valid2 = np.array([False, True, True, True])
    w2, r2, _ = cluster_step(best, strength, valid2, validate_first=False)
    assert w2 == [1, 2, 3] and r2 == []


def test_yaw_alternatives_are_at_least_10_degrees_apart():
    members = {0: np.array([0, 1, 2, 3])}
    strength = np.array([0.9, 0.8, 0.7, 0.6])
    yaw = np.radians([0.0, 5.0, 20.0, 40.0])
    groups = yaw_alternatives([0], members, strength, yaw, max_alternatives=2)
    assert groups == [[0, 2, 3]]
    assert yaw_alternatives([0], members, strength, yaw, max_alternatives=0) == [[0]]


def test_final_verdicts_reject_an_outline_leaving_the_image(primed):
    cam = primed.camera
    k = 5
    fits = Fits(np.array([k]), np.ones(1), np.zeros(1), np.zeros(1),
                best=np.array([[0, 1, 2, 3]]), strength=np.ones(1))
    inside = make_detection("outlet", primed.poses_base[k], primed, 0, fits, primed.uv[[k]],
                            OrientedEdges.empty(cam.width), SenseParams(), rescore=False)
    inside.edges_seen, inside.pose_checked = 4, inside.pose_base
    outside = make_detection("outlet", primed.poses_base[k], primed, 0, fits,
                             primed.uv[[k]], OrientedEdges.empty(cam.width), SenseParams(),
                             rescore=False)
    outside.corners_px = outside.corners_px + [cam.width, 0]
    outside.edges_seen, outside.pose_checked = 4, outside.pose_base
    kept, rejected = final_verdicts([inside, outside], primed, SenseParams(), NoValidator(),
                                    on_wall=False)
    assert kept == [inside] and rejected == [outside]
    assert outside.reason.startswith("in_view(camera)")
    assert len(nms([inside, inside], 0.15)) == 1
