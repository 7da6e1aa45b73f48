"""Sequences: the ground truth in odom agrees with what the renderer draws, and the bag
gives back the exact camera poses the frames were rendered from."""

import argparse
import json

import numpy as np
import pytest

from bpcsp.errors import InputError
from bpcsp.geometry import Camera, Pose
from bpcsp.synth import make_sequence, render_linear, sequence_truth, write_sequence_bag
from bpcsp.synth._sequence import VIBRATION
from bpcsp.cli._sequence import add_sequence_args, cmd_synth_sequence

SMALL = Camera.from_fov(320, 240, 60.0)
TINY = Camera.from_fov(128, 96, 60.0)


def _side_point(obj):
    """A point on the plate's flat face, 60 % of the way to its right edge (clear of the
    sockets, the toggle lever and the screws), in the object frame."""
    hw = obj["model"].size[1] / 2
    return np.array([0.0, 0.6 * (hw - 0.004), 0.0])


@pytest.mark.parametrize("kind,frames", [("approach", (0, 5)), ("drive-by", (1, 4)),
                                         ("pan", (0, 3))])
def test_projected_objects_lie_on_their_rendered_plates(kind, frames):
    seq = make_sequence(kind, "easy", n_frames=6, camera=SMALL)
    checked = 0
    for i in frames:
        scene = seq.scene_at(i)
        _, pid = render_linear(scene, supersample=1)
        cam = seq.camera_in_odom(seq.stamps[i])
        for obj in seq.objects:
            point_odom = seq.object_in_odom(obj).apply(_side_point(obj))
            uv = SMALL.project_points(cam.inverse().apply(point_odom))
            if not np.all(np.isfinite(uv)):
                continue
            u, v = np.rint(uv).astype(int)
            if not (2 <= u < SMALL.width - 2 and 2 <= v < SMALL.height - 2):
                continue
            k = scene.primitives.index(obj["prim"])
            assert pid[v, u] == k, (kind, i, obj["id"], pid[v, u])
            # a point on the wall 12 mm beyond the plate's edge on the camera's side
            # is not the plate
            obj_pose = seq.object_in_odom(obj)
            side = np.sign(obj_pose.inverse().apply(cam.xyz)[1]) or 1.0
            edge = obj["model"].size[1] / 2 + 0.012
            off = obj_pose.apply([-obj["model"].thickness, side * edge, 0.0])
            uo, vo = np.rint(SMALL.project_points(cam.inverse().apply(off))).astype(int)
            if 0 <= uo < SMALL.width and 0 <= vo < SMALL.height:
                assert pid[vo, uo] != k
            checked += 1
    assert checked >= 3


def test_bag_round_trip_gives_the_rendered_camera_poses(tmp_path):
    from bpcsp.io import open_source

    seq = make_sequence("approach", "low-contrast", n_frames=4, camera=TINY)
    res = write_sequence_bag(tmp_path / "seq", seq)
    assert res["counts"] == {"/tf_static": 1, "/tf": 16, "/camera/camera_info": 4,
                             "/camera/image_raw/compressed": 4}
    truth = json.loads((tmp_path / "seq_truth.json").read_text())
    frames = list(open_source(tmp_path / "seq"))
    assert len(frames) == 4 and all(f.ok for f in frames)
    for f, tr in zip(frames, truth["frames"]):
        assert f.stamp == pytest.approx(tr["stamp"], abs=1e-9)
        want = Pose(tr["camera_in_odom"]["xyz"], tr["camera_in_odom"]["quat_xyzw"])
        assert f.camera_in_fixed.allclose(want, atol=1e-9)
        assert f.camera_in_fixed.allclose(seq.camera_in_odom(f.stamp), atol=1e-9)
        assert f.image.shape == (96, 128, 3)
        np.testing.assert_allclose(f.camera.K, TINY.K)
    assert frames[0].base_in_fixed.allclose(Pose.identity(), atol=1e-12)   # odom = start
    ids = [o["id"] for o in truth["objects"]]
    assert ids == ["light_switch_0", "outlet_0", "outlet_1"]
    heights = {o["id"]: o["xyz"][2] for o in truth["objects"]}
    assert heights["outlet_0"] == pytest.approx(0.3048) and \
        heights["light_switch_0"] == pytest.approx(48 * 0.0254)


def test_ros1_and_sqlite3_bags_and_raw_images(tmp_path):
    from bpcsp.io import open_source

    seq = make_sequence("pan", "decoy", n_frames=3, camera=TINY)
    write_sequence_bag(tmp_path / "seq.bag", seq, compressed=False)
    assert (tmp_path / "seq_truth.json").exists()
    write_sequence_bag(tmp_path / "sq", seq, storage="sqlite3")
    a, b = list(open_source(tmp_path / "seq.bag")), list(open_source(tmp_path / "sq"))
    assert [f.ok for f in a + b] == [True] * 6
    for fa, fb in zip(a, b):
        assert fa.camera_in_fixed.allclose(fb.camera_in_fixed, atol=1e-12)
        assert np.abs(fa.image.astype(int) - fb.image.astype(int)).mean() < 4  # raw vs JPEG


def test_motions_cover_the_views_the_issue_asks_for():
    # drive-by: both outlets from about 80 deg to 10 deg off the wall's normal
    seq = make_sequence("drive-by", "easy", n_frames=40)
    tr = sequence_truth(seq)
    ang = {k: [f["objects"][k]["view_angle_deg"] for f in tr["frames"]]
           for k in ("outlet_0", "outlet_1")}
    assert ang["outlet_0"][0] == pytest.approx(80.0, abs=0.5)
    assert min(ang["outlet_0"]) < 10.5
    assert ang["outlet_1"][-1] == pytest.approx(10.0, abs=0.5)
    assert ang["outlet_1"][0] > 80.0
    # approach: 3.0 m -> 1.6 m from the aim point, 55 deg -> square
    seq = make_sequence("approach", "easy", n_frames=10)
    tr = sequence_truth(seq)
    a0 = [f["objects"]["outlet_0"]["view_angle_deg"] for f in tr["frames"]]
    assert a0[0] > 50 and a0[-1] < 6
    d0 = [f["objects"]["outlet_0"]["distance_m"] for f in tr["frames"]]
    assert d0[0] > 2.9 and d0[-1] < 1.8


def test_pan_takes_the_outlet_out_of_view_and_back():
    seq = make_sequence("pan", "challenge", n_frames=10, camera=TINY)
    from bpcsp.synth import render_scene

    truths = [render_scene(seq.scene_at(i))[1] for i in (0, 5, 9)]
    tr = sequence_truth(seq, [truths[0]] + [None] * 4 + [truths[1]] + [None] * 3
                        + [truths[2]])
    seen = [tr["frames"][i]["objects"]["outlet_0"].get("in_view") for i in (0, 5, 9)]
    assert seen == [True, False, True]
    assert tr["frames"][5]["objects"]["outlet_0"]["visible_fraction"] == 0.0


def test_vibration_is_small_known_and_present():
    seq = make_sequence("approach", "easy", n_frames=20)
    tr = sequence_truth(seq)
    pitch_amp = VIBRATION["pitch_rad"][0]
    devs = []
    for f in tr["frames"]:
        link = Pose(f["camera_link_in_base"]["xyz"], f["camera_link_in_base"]["quat_xyzw"])
        devs.append((seq.mount.angle_to(link), seq.mount.distance_to(link)))
    devs = np.array(devs)
    assert devs[:, 0].max() <= np.hypot(pitch_amp, VIBRATION["roll_rad"][0]) + 1e-9
    assert devs[:, 0].max() > 0.3 * pitch_amp
    assert devs[:, 1].max() <= VIBRATION["z_m"][0] + 1e-9
    assert tr["vibration"]["pitch_rad"]["frequency_hz"] == 3.1


def test_bad_arguments():
    with pytest.raises(InputError, match="unknown sequence 'spin'; expected one of approach, "
                       "drive-by, pan"):
        make_sequence("spin")
    with pytest.raises(InputError, match="unknown scenario 'switch'"):
        make_sequence("pan", "switch")
    with pytest.raises(InputError, match="expected 2 to 10000 frames"):
        make_sequence("pan", n_frames=1)


def test_cli_hook_writes_bags_and_truth(tmp_path, capsys):
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenarios")
    add_sequence_args(ap)
    args = ap.parse_args(["--out", str(tmp_path), "--sequence", "pan", "--frames", "2",
                          "--image-size", "64x48", "--scenarios", "easy"])
    assert cmd_synth_sequence(args) == 0
    assert "wrote" in capsys.readouterr().out
    assert (tmp_path / "pan_easy").is_dir() and (tmp_path / "pan_easy_truth.json").exists()
    with pytest.raises(InputError, match="exists already"):
        cmd_synth_sequence(args)
    bad = ap.parse_args(["--out", str(tmp_path), "--sequence", "pan", "--image-size", "big"])
    with pytest.raises(InputError, match="expected WIDTHxHEIGHT"):
        cmd_synth_sequence(bad)


def test_video_with_stamped_poses_round_trip(tmp_path):
    from bpcsp.io import open_source
    from bpcsp.synth import write_sequence_video

    seq = make_sequence("drive-by", "easy", n_frames=3, camera=TINY)
    res = write_sequence_video(tmp_path / "drive.avi", seq)
    frames = list(open_source(res["video"], camera_info=res["camera_info"],
                              poses=res["poses"]))
    assert len(frames) == 3 and all(f.ok for f in frames)
    for i, f in enumerate(frames):
        assert f.stamp == seq.stamps[i]
        assert f.camera_in_fixed.allclose(seq.camera_in_odom(seq.stamps[i]), atol=1e-12)
    assert json.loads((tmp_path / "drive_truth.json").read_text())["kind"] == "drive-by"
    with pytest.raises(InputError, match="exists already"):
        write_sequence_video(tmp_path / "drive.avi", seq)


def test_bpcsp_synth_sequence_command(tmp_path, capsys):
    from bpcsp.cli import main

    out = tmp_path / "seqs"
    assert main(["synth", "--sequence", "approach", "--frames", "2", "--image-size", "64x48",
                 "--scenarios", "decoy", "--storage", "ros1", "--out", str(out)]) == 0
    assert (out / "approach_decoy.bag").is_file() and (out / "approach_decoy_truth.json").exists()
    assert main(["synth", "--sequence", "spin", "--out", str(tmp_path / "x")]) == 2
    assert "bpcsp: error: --sequence: unknown sequence 'spin'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
