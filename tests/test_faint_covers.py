"""Covers the line's sensors missed with the true wall bound (issue 16, items 4-5): a
white cover in a table's shadow (a step of a few gray levels along its outline), a
cover half hidden by a chair's slat (half of each socket hidden) -- the faint line
sensor (``_line_faint``) and the openings' profile on the visible side
(``_socket_pitch.pitch_confirms_visible``); decoy plates in the cover's place are
still never reported.  Ground truth from the renderer, the true wall given."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from _plates import swapped
from bpcsp.detectors import Detector, HierarchyParams, get_target
from bpcsp.detectors._line_partial import PartialParams
from bpcsp.detectors._line_sensing import LineSensingParams
from bpcsp.detectors._socket_pitch import pitch_confirms_visible
from bpcsp.evaluate._wall_oracle import _true_wall
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()

#: the line's sensors without the faint pass (as before it)
NO_FAINT = replace(HierarchyParams(), line_sensing=LineSensingParams(
    min_support=0.6, partial=PartialParams(faint=None)))


def _found(img, gt, hierarchy=None):
    """Whether the default method with the true wall reports the cover within 5 cm."""
    cib = parse_camera_pose(gt["camera_pose"])
    det = Detector("outlet", CAM, cib, hierarchy=hierarchy)
    res = det.detect(img, wall=_true_wall(gt, cib, "test"))
    here = np.asarray(gt["objects"][0]["xyz"], float)
    return any(np.linalg.norm(np.asarray(d.pose_base.xyz) - here) < 0.05
               for d in res.detections)


# room scenes the line's sensors missed with the true wall, as the rooms 96 set
# (synth --seed 3) renders them: a white cover in a table's shadow (room 0 deg 1.5 m),
# covers half hidden by a chair's slat (room-furniture)
MISSED = [("room", 0, 1.5, 1), ("room-furniture", 0, 1.5, 1),
          ("room-furniture", 45, 2.0, 1), ("room-furniture", 45, 2.25, 0)]


@pytest.mark.parametrize("scenario,angle,distance,repeat", MISSED)
def test_a_faint_or_half_hidden_cover_is_found_on_the_true_wall(scenario, angle, distance,
                                                                repeat):
    img, gt = render_scene(make_scene(scenario, angle, distance, repeat, seed=3))
    assert _found(img, gt), (scenario, angle, distance, repeat)
    assert not _found(img, gt, NO_FAINT), "found without the faint pass: not its case"


@pytest.mark.slow
def test_no_decoy_plate_shows_both_openings_on_any_side():
    # at their true poses over rendered rooms (seeds not tuned on): no decoy plate
    # (data jack, blank, decora, 2-gang) shows the cover's two openings at the model's
    # extent on the face's centre line or either side of it
    model = get_target("outlet").model
    decoys = [0, 0]
    for seed in range(60, 63):
        for scenario in ("room-plates", "room-furniture"):
            for angle in (0, 45):
                img, gt = render_scene(make_scene(scenario, angle, 1.75 + 0.25 * (seed % 3),
                                                  seed % 2, seed=seed))
                cib = parse_camera_pose(gt["camera_pose"])
                for d in gt.get("decoys", []):
                    if d.get("kind") == "plate":
                        decoys[0] += 1
                        decoys[1] += pitch_confirms_visible(
                            img, model, CAM, cib, Pose(d["xyz"], d["quat_xyzw"]))
    assert decoys[0] >= 10, decoys
    assert decoys[1] == 0, decoys


@pytest.mark.parametrize("kind", ["data_jack", "blank_plate", "decora_switch"])
@pytest.mark.slow
def test_a_plate_in_place_of_the_cover_is_never_reported_on_the_true_wall(kind):
    # with the true wall bound every sensor of the line runs on it, the faint one
    # last: a decoy plate at the cover's place is not reported
    for seed, angle in ((0, 0), (0, 45), (1, 0), (2, 45)):
        img, gt = render_scene(swapped(kind, angle, seed, scenario="room-furniture"))
        assert not _found(img, gt), (kind, seed, angle)


@pytest.mark.parametrize("kw", [dict(step_px=0), dict(window_px=-1.0), dict(min_edges=0),
                                dict(min_edges=2.5), dict(max_candidates=True),
                                dict(pitch="x"), dict(z_clip=float("nan"))])
def test_faint_params_are_checked(kw):
    from bpcsp.detectors._line_faint import FaintParams
    from bpcsp.errors import InputError
    with pytest.raises(InputError) as e:
        FaintParams(**kw)
    assert e.value.field == next(iter(kw))
    with pytest.raises(InputError):
        PartialParams(faint="x")
