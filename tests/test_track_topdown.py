"""Mapped objects verified and refined top-down (bpcsp/stream/_topdown.py, issue 15).

Ground truth from rendered frames (tests/_track_sequences.py): the fixed frame is the
scene's wall frame W, the wall the plane x = 0 (normal +X, along it +Y).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _track_sequences import render_sequence  # noqa: E402

from bpcsp.constraints import Ontology  # noqa: E402
from bpcsp.stream import Tracker  # noqa: E402
from bpcsp.stream._topdown import TopDownItem, refine_top_down  # noqa: E402

WALL_BASIS = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])   # (s, z)


@pytest.fixture(scope="module")
def views():
    """Three static views of the easy outlet (30 deg, 1.8 m) and of the taped one."""
    return {sc: render_sequence(sc, "static", 3) for sc in ("easy", "challenge")}


@pytest.fixture(scope="module")
def outlet():
    return Ontology.load("residential")["outlet"].model()


def _item(model, theta):
    dirs = model.points[model.edges[:, 1]] - model.points[model.edges[:, 0]]
    across = np.abs(dirs[:, 1]) < 0.7 * np.linalg.norm(dirs, axis=1)
    return TopDownItem(model.points, model.edges, np.asarray(theta, float), WALL_BASIS,
                       np.array([0.05, 0.05]), across, float(model.thickness),
                       ((0, 2), (1, 3)))


def test_refines_a_perturbed_prediction_onto_the_outlet(views, outlet):
    """Predictions off by up to 1.2 cm along the wall and 8 mm in height (up to ~4 px):
    the refinement verifies them and lands within 2.5 mm along the wall (the rendered
    cover's bevel biases it by 1-2 mm) in at least 90% of 20 seeded cases."""
    rng = np.random.default_rng(0)
    ok = 0
    n = 20
    for i in range(n):
        f = views["easy"][i % 3]
        t = f.truth["outlet"][0]
        truth = np.r_[t.xyz, t.euler[0]]
        th0 = truth + np.r_[0.0, rng.uniform(-0.012, 0.012), rng.uniform(-0.008, 0.008), 0.0]
        res = refine_top_down(f.image, f.camera, f.camera_in_fixed, [_item(outlet, th0)])[0]
        ok += bool(res.ok and not res.partial and abs(res.theta[1] - truth[1]) < 0.0025)
    assert ok >= 0.9 * n, ok


def test_nothing_is_verified_on_the_bare_wall(views, outlet):
    """The outline predicted where there is no outlet (20-60 cm beside it, on bare
    wall): never verified -- the top-down check does not invent objects."""
    for sc in ("easy", "challenge"):
        for f in views[sc]:
            t = f.truth["outlet"][0]
            items = [_item(outlet, np.r_[t.xyz + [0.0, dy, 0.0], t.euler[0]])
                     for dy in (-0.6, -0.4, -0.2, 0.2, 0.4, 0.6)]
            res = refine_top_down(f.image, f.camera, f.camera_in_fixed, items)
            assert not any(r.ok for r in res), [r.reason for r in res]


def test_batch_equals_one_by_one(views, outlet):
    """Several objects in one batch give what each gives alone (the windows packed in
    one gradient do not leak into each other; the noise sigma is the frame's, so on
    bare wall only the verdict is compared)."""
    f = views["easy"][0]
    t = f.truth["outlet"][0]
    items = [_item(outlet, np.r_[t.xyz + [0.0, dy, 0.0], t.euler[0]])
             for dy in (0.004, -0.3, 0.25)]
    together = refine_top_down(f.image, f.camera, f.camera_in_fixed, items)
    for it, r in zip(items, together):
        alone = refine_top_down(f.image, f.camera, f.camera_in_fixed, [it])[0]
        assert r.ok == alone.ok
        if r.ok:
            assert np.allclose(r.theta, alone.theta, atol=2e-4)
    assert together[0].ok and not together[1].ok and not together[2].ok


def _in_view(f, model) -> bool:
    """The whole outline in the image and in front (the tape may cover it)."""
    pc = f.camera_in_fixed.inverse().compose(f.truth["outlet"][0]).apply(model.points)
    uv = f.camera.project_points(pc)
    return bool(np.all(pc[:, 2] > 0.1) and np.all(np.isfinite(uv)) and uv.min() >= 1 and
                np.all(uv.max(0) <= [f.camera.width - 2, f.camera.height - 2]))


@pytest.fixture(scope="module")
def challenge_departure():
    return render_sequence("challenge", "departure", 14)


@pytest.mark.slow
def test_taped_cover_followed_to_a_grazing_view(challenge_departure):
    """The taped cover of `challenge`, mapped square on and followed to 86 deg: once
    mapped, detected in >= 85% of the frames in view, the map within 5 mm; frames
    that see only two opposite edges report the map's position along the wall."""
    tr = Tracker(targets=("wall", "outlet"))
    results = [tr.update(f.image, f.camera, f.camera_in_fixed, f.stamp)
               for f in challenge_departure]
    m = tr.map.to_dict()
    assert [o["entity"] for o in m["objects"]] == ["outlet"]
    o = m["objects"][0]
    truth = challenge_departure[0].truth["outlet"][0]
    assert np.linalg.norm(np.subtract(o["xyz"], truth.xyz)) <= 0.005
    mapped_at = next(i for i, r in enumerate(results)
                     if any(d.get("status") == "confirmed" for d in r.detections
                            if d["entity"] == "outlet"))
    later = [any(d.get("track") == o["id"] for d in r.detections)
             for f, r in zip(challenge_departure[mapped_at + 1:], results[mapped_at + 1:])
             if _in_view(f, tr.models["outlet"])]
    assert len(later) >= 8 and np.mean(later) >= 0.85, later
    for r in results:
        for d in r.detections:
            if d.get("source") == "top_down (partial)":
                assert abs(d["xyz"][1] - truth.xyz[1]) <= 0.006


def test_an_object_on_a_never_mapped_wall_track_is_adopted_by_the_mapped_wall():
    """The first frames can leave a duplicate wall track that never reaches the map;
    an object parented to it is re-parented to the mapped wall it lies on (so that
    wall is implied when the object is in view), and not to a wall it is not on."""
    from bpcsp.stream import Measurement, SceneMap

    m = SceneMap("odom")
    stale = m.new_track("wall", "wall")
    stale.add(Measurement(0.0, np.array([0.0, 0.0]), np.diag([1e-4, 1e-4]),
                          np.array([1.0, 0.0]), np.pi, 0))
    wall = m.new_track("wall", "wall")
    for i in range(3):
        wall.add(Measurement(float(i), np.array([0.0, 0.0]), np.diag([1e-6, 1e-6]),
                             np.array([1.5, 0.01 * i]), np.pi, i))
    assert wall.in_map and not stale.in_map
    obj = m.new_track("outlet", "object", parent=stale.id)
    obj.wall_offset = 0.006
    obj.add(Measurement(0.0, np.array([0.006, 0.2, 0.3, 0.0]), np.diag([1e-6] * 4),
                        np.array([1.5, 0.0]), np.pi, 0))
    m.adopt(obj)
    assert obj.parent == wall.id
    off = m.new_track("outlet", "object", parent=stale.id)
    off.wall_offset = 0.006
    off.add(Measurement(0.0, np.array([0.3, 0.2, 0.3, 0.0]), np.diag([1e-6] * 4),
                        np.array([1.5, 0.0]), np.pi, 0))        # 30 cm off the wall
    m.adopt(off)
    assert off.parent == stale.id
