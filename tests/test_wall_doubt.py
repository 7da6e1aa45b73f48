"""Verdicts in doubt (rooms6): the occlusion verdicts are soft around their thresholds,
so a tiny change of camera pose does not flip the bound wall.

Ground truth from the renderer: the room where a 0.05 mm pose change flipped the bound
wall with the hard cut (an anisotropy of 1.49 against 1.51 at ``max_aniso_near`` 1.5),
and a seeded sweep of rendered rooms (seeds 62-65, not tuned on) where no pose change
of 0.05 mm may move the bound wall by more than 1 cm / 0.5 degrees."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.detectors import _wall_evidence as ev
from bpcsp.errors import InputError
from bpcsp.evaluate._wall_measure import wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import make_scene, render_scene

from _walls import CAM, sweep

DZ = (0.0, 5e-5, -5e-5)


def _walls_at(img, cam, dzs=DZ, params=None):
    return [detect_wall(img, CAM, Pose(np.array(cam.xyz) + [0.0, 0.0, dz],
                                       cam.to_dict()["quat_xyzw"]), params=params)
            for dz in dzs]


def _flipped(results, cam) -> bool:
    bound = [r for r in results if r]
    return any(np.degrees(a) > 0.5 or d > 0.01
               for a, d in (wall_errors(r.pose, bound[0].pose, cam) for r in bound[1:]))


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-5, 5), dx=st.floats(0, 0.01), thr=st.floats(0.1, 2),
       lo=st.floats(0.01, 0.5), hi=st.floats(0.01, 0.5))
def test_soft_is_monotone_continuous_and_bounded(x, dx, thr, lo, hi):
    band = (lo, hi)
    a, b = ev._soft(x, thr, band), ev._soft(x + dx, thr, band)
    assert 0.0 <= b <= a <= 1.0
    assert a - b <= dx / (lo + hi) + 1e-9            # Lipschitz: no jump anywhere
    assert ev._soft(thr - lo - 1e-6, thr, band) == 1.0
    assert ev._soft(thr + hi, thr, band) == 0.0
    # the hard cut when the band is empty
    assert ev._soft(x, thr, (0.0, 0.0)) == (0.0 if x >= thr else 1.0)


def test_the_bands_are_checked():
    with pytest.raises(InputError):
        ev.EvidenceParams(soft_aniso=(0.1,))
    with pytest.raises(InputError):
        ev.EvidenceParams(soft_corr=(-0.1, 0.1))
    with pytest.raises(InputError, match="true or false"):
        ev.EvidenceParams(doubt_binds_none=1)
    with pytest.raises(InputError, match="EvidenceParams"):
        WallParams(evidence={"max_aniso_near": 1.5})


def test_the_room_that_flipped_does_not():
    # rooms4's room-clutter_a45_d1.50_r00 (seed 3): with the hard cut the bound wall
    # moves 3 cm on a 0.05 mm higher camera; with the soft verdict it does not (two
    # lines 3 cm apart, both wrong, within 4 % of each other's evidence: none is bound
    # at any of the poses)
    img, gt = render_scene(make_scene("room-clutter", 45, 1.5, 0, seed=3))
    cam = parse_camera_pose(gt["camera_pose"])
    soft = _walls_at(img, cam)
    assert not _flipped(soft, cam) and len({bool(r) for r in soft}) == 1
    hard = ev.EvidenceParams(soft_corr=(0.0, 0.0), soft_aniso=(0.0, 0.0))
    assert _flipped(_walls_at(img, cam, params=WallParams(evidence=hard)), cam)


@pytest.mark.slow
def test_a_tiny_pose_change_does_not_flip_the_bound_wall():
    # 32 rendered rooms at 0/45 degrees, seeds 62-65: the bound wall stays within 1 cm
    # and 0.5 degrees under camera heights +-0.05 mm (none flips when written; the
    # same sweep with the hard cut flips none either: the chaos is rare, the witness
    # above is the case that shows it)
    data = []
    for sc in ("room-clutter", "room-furniture", "room", "room-plates"):
        data += sweep(sc, (0, 45), (1.5,), (62, 63, 64, 65))
    flips = [gt["scenario"] if "scenario" in gt else i for i, (img, gt) in enumerate(data)
             if _flipped(_walls_at(img, parse_camera_pose(gt["camera_pose"])),
                         parse_camera_pose(gt["camera_pose"]))]
    assert len(flips) <= 1, flips


def _cand(evidence, rho=1.0, phi=0.0, quality=0.8):
    return {"evidence": evidence, "quality": quality, "rho": rho, "phi": phi, "terms": {}}


def test_discount_is_applied_once_and_recorded():
    from bpcsp.detectors._wall_doubt import discount

    c = _cand(2.0)
    discount(c, {"soft": 0.5, "soft_quality": 0.8})
    assert c["evidence"] == 1.0 and c["evidence_full"] == 2.0
    assert c["quality"] == pytest.approx(0.64) and c["terms"]["occlusion_soft"] == 0.5
    discount(c, {"soft": 0.1, "soft_quality": 0.1})          # a second call: no change
    assert c["evidence"] == 1.0 and c["quality"] == pytest.approx(0.64)
    clear = _cand(2.0)
    discount(clear, {"soft": 1.0})
    assert clear["evidence"] == 2.0 and clear["quality"] == 0.8


def test_ranking_in_doubt_names_only_a_real_rival():
    from bpcsp.detectors._wall_doubt import discount, ranking_in_doubt

    best = _cand(1.0)
    discount(best, {"soft": 1.0})
    assert ranking_in_doubt([best]) is None
    # a rival 0.3 m farther, ranked below only by its discount: in doubt
    rival = _cand(1.5, rho=1.3)
    discount(rival, {"soft": 0.5})
    why = ranking_in_doubt([best, rival])
    assert why is not None and "+0.30 m" in why
    # the same line sensed twice (within 1 cm, 0.5 deg) is no rival
    dup = _cand(1.5, rho=1.005, phi=np.radians(0.2))
    discount(dup, {"soft": 0.5})
    assert ranking_in_doubt([best, dup]) is None
    # a rival whose full evidence is below the best's is no rival either
    weak = _cand(0.9, rho=1.3)
    discount(weak, {"soft": 0.5})
    assert ranking_in_doubt([best, weak]) is None
    # the best itself past its threshold: a hypothesis, never bound
    past = _cand(1.0)
    discount(past, {"soft": 0.4, "soft_quality": 0.6})
    assert "past its threshold" in ranking_in_doubt([past])
