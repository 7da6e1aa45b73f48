"""An ivory cover on a gray wall is found in chroma, a half-hidden cover's wider socket
scan keeps to plates (issue 16, items 4-5; docs/plate_checks.md, "Plates6").  The
line's partial sensor is run on the renderer's true wall, given the decoded frame (the
hook ``Detector`` passes: ``sense_line_partial(..., frame=)``); ground truth from the
renderer."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bpcsp.constraints import SceneGraph
from bpcsp.detectors import Detector, get_target
from bpcsp.detectors._line_chroma import chroma_distance
from bpcsp.detectors._line_partial import sense_line_partial
from bpcsp.detectors._socket_pitch import confirming_columns, margins_dark
from bpcsp.evaluate._wall_oracle import _true_wall
from bpcsp.features import to_gray
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene
from bpcsp.synth._room import COVERS, _plate_model, _wall_plate
from bpcsp.synth._scene import OUTLET_HEIGHT

CAM = default_camera()

#: ivory covers fully in view that no gray sensor of the true wall's line measures
#: (rooms 96 = synth --seed 3, held-out rooms --seed 22; both at 0 degrees, 1.5 m)
IVORY = [("room-furniture", 0, 1.5, 0, 3), ("room-furniture", 0, 1.5, 0, 22)]


def _line_found(img, gt, frame):
    """Whether the line's partial sensor on the true wall (then the checks after a fit)
    reports a plate within 5 cm of the cover, and whether it reported anything."""
    cib = parse_camera_pose(gt["camera_pose"])
    det = Detector("outlet", CAM, cib)
    w = _true_wall(gt, cib, "test")
    scene = SceneGraph(det.ontology, CAM, cib)
    scene.bind("wall", w.pose)
    on = Detector(det.target, CAM, cib, scene=scene, params=det.params,
                  ontology=det.ontology, hierarchy=det.hierarchy)
    on.prime()
    gray = to_gray(img)
    res = sense_line_partial(gray, on.primed, on.validator, "outlet",
                             det.hierarchy.line_sensing, frame=frame)
    if res is None:
        return False, False
    det._verify(gray, res, w)
    here = np.asarray(gt["objects"][0]["xyz"], float)
    near = any(np.linalg.norm(np.asarray(d.pose_base.xyz) - here) < 0.05
               for d in res.detections)
    return near, bool(res.detections)


@pytest.mark.parametrize("scenario,angle,distance,repeat,seed", IVORY)
def test_an_ivory_cover_on_a_gray_wall_is_found_in_chroma(scenario, angle, distance,
                                                         repeat, seed):
    sc = make_scene(scenario, angle, distance, repeat, seed=seed)
    img, gt = render_scene(sc)
    assert gt["room"]["cover"] == "ivory"
    assert _line_found(img, gt, img)[0], "not found with the colour frame"
    assert not _line_found(img, gt, None)[0], "found in gray: not the chroma pass's case"


@pytest.mark.parametrize("kind", ["blank_plate", "decora_switch", "data_jack"])
def test_an_ivory_plate_in_place_of_the_cover_is_never_reported(kind):
    # the same ivory rooms, the cover replaced by another plate of the cover's colour:
    # its outline shows in chroma as the cover's does, its openings do not
    for scenario, angle, distance, repeat, seed in IVORY + [("room-furniture", 45, 1.75, 0, 3)]:
        sc = make_scene(scenario, angle, distance, repeat, seed=seed)
        cover = sc.objects[0]
        _, prim = _wall_plate("decoy_here", _plate_model(kind), 0.0, OUTLET_HEIGHT,
                              COVERS["ivory"], group="outlet")
        prims = [prim if p is cover["prim"] else p for p in sc.primitives]
        sc = dataclasses.replace(sc, primitives=prims, objects=[dict(cover, prim=prim)])
        img, gt = render_scene(sc)
        assert not _line_found(img, gt, img)[1], (kind, scenario, angle, seed)


def test_chroma_distance_is_zero_on_the_wall_and_steps_up_on_a_coloured_plate():
    img = np.full((60, 80, 3), (120, 130, 140), np.uint8)      # a gray-blue wall
    img[20:40, 30:50] = (90, 140, 170)                          # an ivory patch
    ch = chroma_distance(img, (0, 0, 80, 60))
    assert ch.shape == (60, 80) and ch.dtype == np.float32
    assert np.all(ch[:15] == 0) and ch[30, 40] * 255 > 20
    assert chroma_distance(img[..., 0], (0, 0, 80, 60)) is None  # a gray frame
    assert np.all(chroma_distance(img, (0, 0, 40, 30))[:, 40:] == 0)  # outside the roi


def test_a_cover_bounds_its_openings_and_a_floor_below_them_does_not():
    # at the true pose of rendered covers whose openings' profile confirms, the face's
    # margins beyond the openings are the face's; painted dark from just below the
    # lower opening down across the frame (a baseboard over floor planks), they are not
    model = get_target("outlet").model
    n = 0
    for seed in (0, 1, 2):
        img, gt = render_scene(make_scene("room-plates", 0, 1.5, 0, seed=seed))
        cib = parse_camera_pose(gt["camera_pose"])
        o = gt["objects"][0]
        pose = Pose(o["xyz"], o["quat_xyzw"])
        cols = list(confirming_columns(img, model, CAM, cib, pose))
        if not cols:
            continue
        n += 1
        assert all(margins_dark(img, model, CAM, cib, pose, q) is False for q in cols), seed
        # the image rows from 0.4 in below the cover's centre to its bottom edge + 2 cm
        R = pose.rotation.as_matrix()
        pts = np.stack([np.asarray(o["xyz"]) - 0.036 * R[:, 2],
                        np.asarray(o["xyz"]) - 0.08 * R[:, 2]])
        uv = CAM.project_points(cib.inverse().apply(pts))
        y0, y1 = int(np.ceil(uv[0][1])), int(np.ceil(uv[1][1]))
        dark = img.copy()
        dark[y0:y1] = (dark[y0:y1] * 0.55).astype(np.uint8)
        # the same openings' columns with the margins below them darkened
        assert all(margins_dark(dark, model, CAM, cib, pose, q) is True for q in cols), seed
    assert n >= 2, n


def test_window_width_and_chroma_params_are_checked():
    from bpcsp.detectors._line_faint import FaintParams
    from bpcsp.errors import InputError
    with pytest.raises(InputError) as e:
        FaintParams(window_width=-0.5)
    assert e.value.field == "window_width"
    assert FaintParams(window_width=0).window_width == 0
