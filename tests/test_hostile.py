"""Hostile input (issue 12): every case is one line on stderr, exit 2, no traceback, fast,
within a memory limit.

The command lines run in ONE child process (``_hostile_runner.py``: the imports are paid
once) whose address space is limited to 1.5 GB (RLIMIT_AS); each case has a 10 s alarm
and must finish in under 2 s.  A few cases also run as their own ``bpcsp`` process to
check the whole path end to end (FIFOs, devices, the decompression bomb under 1 GB).
"""

from __future__ import annotations

import json
import os
import re
import resource
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from _scenes import camera_pose, outlet_pose, write_scene_set

ROOT = Path(__file__).resolve().parent.parent
GB = 1 << 30


def _limit(nbytes):
    def set_limits():
        resource.setrlimit(resource.RLIMIT_AS, (nbytes, nbytes))
    return set_limits


def _png_header(w, h):
    """A PNG that claims w x h pixels (one tiny, truncated IDAT): a decompression bomb's
    header without its gigabytes."""
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(b"\x00" * 100000)) + chunk(b"IEND", b""))


def _jpeg_header(w, h):
    sof = b"\xff\xc0" + struct.pack(">HBHHB", 11, 8, h, w, 1) + b"\x01\x11\x00"
    return b"\xff\xd8" + b"\xff\xe0" + struct.pack(">H", 16) + b"JFIF\x00" + b"\x00" * 9 \
        + sof + b"\xff\xd9"


def _laughs(key_path: str, levels: int = 9) -> str:
    """A "billion laughs" alias bomb whose last alias is used at ``key_path``."""
    lines = ['l0: &l0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        lines.append(f"l{i}: &l{i} [" + ",".join([f"*l{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n" + key_path.replace("BOMB", f"*l{levels - 1}") + "\n"


def _dist(n: int) -> str:
    return f"distortion_coefficients: {{rows: 1, cols: {n}, data: [" + "0, " * (n - 1) + "0]}"


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    """Files for every case, the cases, and the runner's results (run once)."""
    d = tmp_path_factory.mktemp("hostile")
    cib = camera_pose()
    write_scene_set(d, [outlet_pose(1.5, 0, cib)], [3])
    cam_text = (d / "camera_info.yaml").read_text()
    cam = yaml.safe_load(cam_text)
    img, good_cam = str(d / "img0.png"), str(d / "camera_info.yaml")
    pose = " ".join(repr(float(v)) for v in list(cib.xyz) + list(cib.quat_xyzw))

    def write(name, content):
        p = d / name
        (p.write_bytes if isinstance(content, bytes) else p.write_text)(content)
        return str(p)

    def with_cam(**changes):
        c = json.loads(json.dumps(cam))
        for k, v in changes.items():
            if isinstance(v, dict) and isinstance(c.get(k), dict):
                c[k].update(v)
            else:
                c[k] = v
        return yaml.safe_dump(c)

    fifo = str(d / "fifo")
    os.mkfifo(fifo)
    loop = d / "loop"
    os.symlink(loop, loop)
    os.mkdir(d / "adir")

    def detect(camera=good_cam, image=img, *extra, camera_pose=pose):
        return ["detect", image, "--camera", camera, "--camera-pose", camera_pose, *extra]

    big_unused = cam_text + "junk: [" + "0," * 25_000_000 + "0]\n"         # 50 MB
    k = np.array(cam["camera_matrix"]["data"], float)
    cases = {
        # 1. hostile YAML as the camera file
        "nested-lists": (detect(write("c1.yaml", "a: " + "[" * 5000)),
                         r"c1\.yaml: nested deeper than 64 levels"),
        "nested-flow-maps": (detect(write("c2.yaml", "a: " + "{b: " * 3000)),
                             r"c2\.yaml: nested deeper than 64 levels"),
        "nested-block-maps": (detect(write("c3.yaml", "".join(
            "  " * i + f"k{i}:\n" for i in range(600)))), r"c3\.yaml: nested deeper than 64"),
        "alias-bomb-K": (detect(write("c4.yaml", _laughs("camera_matrix: {rows: 3, cols: 3, "
                                                         "data: BOMB}"))),
                         r"c4\.yaml: YAML anchors \(&name\) are not allowed \(line 1\)"),
        "alias-bomb-dist": (detect(write("c5.yaml", _laughs(
            "distortion_coefficients: {rows: 1, cols: 5, data: BOMB}"))),
            r"c5\.yaml: YAML anchors"),
        "alias-only": (detect(write("c6.yaml", cam_text + "x: *nothing\n")),
                       r"c6\.yaml: (YAML aliases|not valid YAML)"),
        "50MB-unused-list": (detect(write("c7.yaml", big_unused)),
                             r"c7\.yaml: file too large \(47\.7 MB; the limit is 1 MB\)"),
        "50MB-comments": (detect(write("c8.yaml", cam_text + "# lol lol lol lol\n"
                                       * 3_000_000)), r"c8\.yaml: file too large"),
        "1e6-distortion": (detect(write("c9.yaml", with_cam(distortion_coefficients="D")
                                        .replace("distortion_coefficients: D", _dist(10 ** 6)))),
                           r"c9\.yaml: file too large"),
        "2e5-distortion": (detect(write("c10.yaml", with_cam(distortion_coefficients="D")
                                        .replace("distortion_coefficients: D", _dist(200000)))),
                           r"c10\.yaml: a list longer than 10000 items"),
        "python-tag": (detect(write("c11.yaml", cam_text + "x: !!python/object/apply:os.system "
                                    "['true']\n")), r"c11\.yaml: YAML tag .* not allowed"),
        "duplicate-key": (detect(write("c12.yaml", cam_text + "image_width: 1\n")),
                          r"c12\.yaml: duplicate key 'image_width'"),
        # 7. nonsense in the camera file
        "singular-R": (detect(write("c13.yaml", with_cam(rectification_matrix={
            "rows": 3, "cols": 3, "data": [2, .5, 0, 0, 3, 0, 0, 0, 0]}))),
            r"c13\.yaml: rectification_matrix: expected a rotation matrix"),
        "focal-1e300": (detect(write("c14.yaml", with_cam(camera_matrix={
            "rows": 3, "cols": 3, "data": [1e300, *k.tolist()[1:]]}))),
            r"c14\.yaml: camera_matrix\.data: absurd magnitude 1e\+300"),
        "width-1e9": (detect(write("c15.yaml", with_cam(image_width=10 ** 9))),
                      r"c15\.yaml: image_width: absurd image size"),
        "non-utf8-camera": (detect(write("c16.yaml", cam_text.encode()
                                         + "camera_name: caméra\n".encode("latin-1"))),
                            r"c16\.yaml: not UTF-8 text \(line \d+"),
        "camera-pose-1e300": (detect(camera_pose="1e300 0 0.5 0.5 -0.5 0.5 -0.5"),
                              r"--camera-pose: camera_pose: absurd camera position 1e\+300 m"),
        "camera-pose-nan": (detect(camera_pose="nan 0 0.5 0.5 -0.5 0.5 -0.5"),
                            r"camera_pose: expected a finite number"),
        # 2. devices, FIFOs, loops, directories
        "fifo-camera": (detect(fifo), r"fifo: not a regular file \(a FIFO\)"),
        "dev-zero-camera": (detect("/dev/zero"),
                            r"/dev/zero: not a regular file \(a character device\)"),
        "dir-camera": (detect(str(d / "adir")), r"adir: not a regular file \(a directory\)"),
        "loop-camera": (detect(str(loop)), r"loop: not a regular file \(a symlink loop\)"),
        "dev-zero-image": (detect(good_cam, "/dev/zero"),
                           r"/dev/zero: not a regular file \(a character device\)"),
        "fifo-image": (detect(good_cam, fifo), r"fifo: not a regular file \(a FIFO\)"),
        "loop-image": (detect(good_cam, str(loop)), r"loop: not a regular file \(a symlink loop\)"),
        "missing-image": (detect(good_cam, str(d / "nope.png")), r"nope\.png: no such image file"),
        "dev-zero-urdf": (["detect", img, "--camera", good_cam, "--urdf", "/dev/zero"],
                          r"/dev/zero: not a regular file \(a character device\)"),
        "fifo-urdf": (["detect", img, "--camera", good_cam, "--urdf", fifo],
                      r"fifo: not a regular file \(a FIFO\)"),
        "dir-urdf": (["detect", img, "--camera", good_cam, "--urdf", str(d / "adir")],
                     r"adir: not a regular file \(a directory\)"),
        "urdf-entities": (["detect", img, "--camera", good_cam, "--urdf", write(
            "lol.urdf", '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "lol">]>'
            '<robot name="&a;"/>')], r"lol\.urdf: not a valid URDF: a DOCTYPE"),
        "dev-zero-manifest": (["detect", "--batch", "/dev/zero", "--out", str(d / "o1.jsonl")],
                              r"/dev/zero: not a regular file \(a character device\)"),
        "fifo-manifest": (["detect", "--batch", fifo, "--out", str(d / "o2.jsonl")],
                          r"fifo: not a regular file \(a FIFO\)"),
        # 3. decompression bombs: refused on the header, before decoding
        "png-20000": (detect(good_cam, write("bomb.png", _png_header(20000, 20000))),
                      r"bomb\.png: image is 20000x20000 but the camera file says 640x480"),
        "png-20000-camera-20000": (detect(write("c17.yaml", with_cam(
            image_width=20000, image_height=20000)), str(d / "bomb.png")),
            r"bomb\.png: image too large: 20000x20000 pixels \(the limit is 64 megapixels\)"),
        "jpeg-60000": (detect(good_cam, write("bomb.jpg", _jpeg_header(60000, 50000))),
                       r"bomb\.jpg: image is 60000x50000 but the camera file says 640x480"),
        "png-header-only": (detect(good_cam, write("cut.png", _png_header(640, 480)[:30])),
                            r"cut\.png: cannot decode image"),
        "random-bytes-image": (detect(good_cam, write("noise.png", np.random.default_rng(
            1).integers(0, 256, 5000, dtype=np.uint8).tobytes())),
            r"noise\.png: cannot decode image"),
    }
    # 1 / 7. hostile and nonsensical models and ontologies (--ontology FILE)
    write("bad_model.yaml", "name: gadget\nrectangle: {width: 3 in, height: 4 in, at: back}\n"
                            "thickness: -2 m\n")
    write("huge_model.yaml", "name: huge\nrectangle: {width: 1e300 m, height: 4 in}\n")
    gadget = ("entities:\n  gadget:\n    kind: object\n    model: {model}\n"
              "    relations:\n      - on: wall\n")
    onto_cases = {
        "model-thickness-negative": (gadget.format(model="bad_model.yaml"),
                                     r"bad_model\.yaml: thickness: expected a thickness from 0"),
        "model-absurd-size": (gadget.format(model="huge_model.yaml"),
                              r"huge_model\.yaml: points: absurd size"),
        "ontology-alias-bomb": (_laughs("entities: {x: {kind: plane, description: BOMB}}"),
                                r"o_ontology-alias-bomb\.yaml: YAML anchors"),
        "ontology-nested": ("entities: " + "[" * 5000, r"nested deeper than 64"),
        "ontology-cycle": ("entities:\n  gadget_a: {kind: plane, relations: [{on: gadget_b}]}\n"
                           "  gadget_b: {kind: plane, relations: [{on: gadget_a}]}\n",
                           r"relations form a cycle: gadget_\w -> gadget_\w -> gadget_\w"),
        "ontology-height-of-object": (
            "entities:\n  gadget_b: {kind: plane}\n"
            "  gadget_a: {kind: plane, relations: [{height_above: {of: gadget_b, value: 1 m}}]}\n",
            r"height_above is measured from a known plane \(the floor\); 'gadget_b' is not one"),
        "ontology-unknown-entity": (
            "entities:\n  gadget_a: {kind: plane, relations: [{on: nowhere}]}\n",
            r"refers to unknown entity 'nowhere'"),
        "ontology-non-utf8": ("entities:\n  caf\xe9: {kind: plane}\n".encode("latin-1"),
                              r"o_ontology-non-utf8\.yaml: not UTF-8 text"),
        "ontology-negative-tolerance": (
            "entities:\n  g: {kind: plane, relations: [{height_above: {of: floor, value: 1 m, "
            "tolerance: -1 in}}]}\n", r"tolerance must not be negative"),
    }
    for name, (text, match) in onto_cases.items():
        cases[name] = (detect(good_cam, img, "--ontology", write(f"o_{name}.yaml", text)),
                       match)
    cases.update(_round2_cases(d, write, detect, with_cam, good_cam, img, pose, k))
    ok_cases = _round2_ok_cases(d, write, cam_pose=json.loads(json.dumps(
        {"parent": "base_link", "child": "camera_optical_frame", **cib.to_dict()})))
    all_argv = [[n, argv] for n, (argv, _) in cases.items()] + \
        [[n, argv] for n, (argv, _) in ok_cases.items()]
    (d / "cases.json").write_text(json.dumps(all_argv))
    before = _snapshot(d)
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    subprocess.run([sys.executable, str(ROOT / "tests" / "_hostile_runner.py"),
                    str(d / "cases.json"), str(d / "results.json")], check=True, env=env,
                   preexec_fn=_limit(int(1.5 * GB)), timeout=600, cwd=d)
    after = _snapshot(d)
    (d / "changed.json").write_text(json.dumps(sorted(p for p in before
                                                      if before[p] != after.get(p))))
    (d / "ok_cases.json").write_text(json.dumps({n: check for n, (_, check) in
                                                 ok_cases.items()}))
    results = json.loads((d / "results.json").read_text())
    return d, cases, results, detect


def _snapshot(d: Path) -> dict:
    """sha1 of every regular file under ``d`` (FIFOs, links to nowhere skipped)."""
    import hashlib

    out = {}
    for p in sorted(d.rglob("*")):
        if p.is_file() and not p.is_symlink() or (p.is_symlink() and p.is_file()):
            out[str(p)] = hashlib.sha1(p.read_bytes()).hexdigest()
    return out


def _round2_cases(d, write, detect, with_cam, good_cam, img, pose, k):
    """Issue 12, round 2 (the fuzz helper's findings; each was a traceback, a hang, an
    input overwritten or a silently wrong default before its fix)."""
    os.link(img, d / "img_hardlink.png")
    fifo = str(d / "fifo")
    cx, cy = float(k[2]), float(k[5])
    write("i1x1.png", cv2.imencode(".png", np.zeros((1, 1, 3), np.uint8))[1].tobytes())
    gt_ok = write("gt_ok.json", "{}")
    write("gt_list.json", "[1, 2]")
    write("gt_bad.json", "{not json")
    write("gt_nocam.json", '{"camera_info": "camera_info.yaml"}')
    det_ok = write("det_ok.jsonl", json.dumps({"image": "img0.png", "detections": []}) + "\n")
    det_int = write("det_int.jsonl", json.dumps({"image": "img0.png", "detections": [5]}) + "\n")

    def manifest(name, **line):
        return write(name, json.dumps({"image": "img0.png", "camera_info": "camera_info.yaml",
                                       **line}) + "\n")

    os.mkdir(d / "tr")
    tr_frames = write("tr/frames.jsonl", json.dumps({"stamp": 1.0, "image": "../img0.png"})
                      + "\n")
    def urdf(name, joints):
        return write(name, '<?xml version="1.0"?><robot name="r"><link name="base_link"/>'
                           '<link name="b"/><link name="camera_optical_frame"/>'
                     + joints + "</robot>")

    fifo_mp4 = str(d / "fifo.mp4")
    os.mkfifo(fifo_mp4)
    os.mkdir(d / "fifobag")
    os.mkfifo(d / "fifobag" / "x.mcap")
    video = write("v.avi", b"RIFF" + b"\x00" * 100)       # --poses is read first
    deep = write("deep.jsonl", "[" * 100000 + "\n")
    search = ["search", img, "--camera", good_cam, "--camera-pose", pose]
    show = ["show", "--camera", good_cam, "--camera-pose", pose]
    return {
        # --draw / --out never overwrite an input (symlinks, hard links followed); a bad
        # path or extension fails before the detection, not after it
        "draw-over-image": (detect(good_cam, img, "--draw", img),
                            r"img0\.png: --draw is an input \(.*img0\.png\); refusing"),
        "draw-over-hardlink": (detect(good_cam, img, "--draw", str(d / "img_hardlink.png")),
                               r"img_hardlink\.png: --draw is an input"),
        "draw-over-camera": (detect(good_cam, img, "--draw", good_cam),
                             r"camera_info\.yaml: --draw is an input"),
        "draw-bad-extension": (detect(good_cam, img, "--draw", str(d / "out.xyz")),
                               r"out\.xyz: --draw: no image writer for this file name"),
        "draw-missing-folder": (detect(good_cam, img, "--draw", str(d / "no" / "o.png")),
                                r"o\.png: --draw: no such folder"),
        "draw-directory": (detect(good_cam, img, "--draw", str(d / "adir")),
                           r"adir: --draw is not a regular file"),
        "search-draw-over-image": (search + ["--draw", img], r"--draw is an input"),
        "show-out-over-image": (show + ["backprojections", "--image", img, "--out", img],
                                r"img0\.png: --out is an input"),
        # nonsense cameras and poses
        "camera-1x1": (detect(write("c1x1.yaml", with_cam(image_width=1, image_height=1)),
                              str(d / "i1x1.png")),
                       r"c1x1\.yaml: image_width: image too small: 1 pixels \(at least 16\)"),
        "focal-1e-9": (detect(write("cf9.yaml", with_cam(camera_matrix={
            "rows": 3, "cols": 3, "data": [1e-9, 0, cx, 0, 1e-9, cy, 0, 0, 1]}))),
            r"cf9\.yaml: camera_matrix: absurd focal length fx=1e-09"),
        "camera-pose-empty": (detect(camera_pose=""), r"--camera-pose: camera_pose: expected 7"),
        # arguments that meant nothing ran, or crashed
        "search-no-targets": (search + ["--targets", ",,"],
                              r"--targets: expected at least one target"),
        "show-fraction-0": (show + ["pose-space", "--fraction", "0", "--out",
                                    str(d / "ps.png")],
                            r"fraction: expected a positive number"),
        "show-fraction-nan": (show + ["pose-space", "--fraction", "nan", "--out",
                                      str(d / "ps.png")], r"fraction: expected a positive"),
        "bench-frames-0": (["bench", "--frames", "0", "--out", str(d / "bench")],
                           r"--frames: expected a positive integer, got 0"),
        "bench-out-file": (["bench", "--out", img], r"img0\.png: --out: not a directory"),
        "experiment-unknown-method": (["experiment", "--quick", "--methods", "magic", "--out",
                                       str(d / "exp")], r"unknown method 'magic'"),
        # score / measure-wall: ground truth read like every other input
        "score-gt-list": (["score", manifest("s1.jsonl", ground_truth="gt_list.json"), det_ok],
                          r"gt_list\.json: expected a JSON object, got list"),
        "score-gt-fifo": (["score", manifest("s2.jsonl", ground_truth="fifo"), det_ok],
                          r"fifo: not a regular file \(a FIFO\)"),
        "score-angle-text": (["score", manifest("s3.jsonl", ground_truth=gt_ok,
                                                angle_deg="x"), det_ok, "--cells"],
                             r"s3\.jsonl \(image 'img0\.png'\): angle_deg: expected a number"),
        "score-detection-not-mapping": (["score", manifest("s4.jsonl", ground_truth=gt_ok),
                                         det_int],
                                        r"det_int\.jsonl: detections: line 1: expected a list "
                                        r"of detections \(mappings\)"),
        "measure-wall-gt-bad-json": (["measure-wall", manifest("m1.jsonl",
                                                               ground_truth="gt_bad.json")],
                                     r"gt_bad\.json: cannot read ground truth \(not valid JSON"),
        "measure-wall-gt-fifo": (["measure-wall", manifest("m2.jsonl", ground_truth="fifo")],
                                 r"fifo: not a regular file \(a FIFO\)"),
        "measure-wall-binary-manifest": (["measure-wall", write("m3.jsonl", b"\x89\xff" * 50)],
                                         r"m3\.jsonl: not UTF-8 text"),
        "measure-wall-gt-no-pose": (["measure-wall", manifest("m4.jsonl",
                                                              ground_truth="gt_nocam.json")],
                                    r"gt_nocam\.json: camera_pose: expected a mapping"),
        # track --out never takes an input's place
        "track-out-over-source": (["track", tr_frames, "--out", str(d / "tr")],
                                  r"tr: --out/frames\.jsonl is an input"),
        # track's sources are files like every other input: a FIFO as the video, as a file
        # of a bag folder or as --poses blocked forever (OpenCV, rosbags, read_text)
        "track-fifo-video": (["track", fifo_mp4, "--out", str(d / "t1"), "--camera", good_cam,
                              "--camera-pose", pose], r"fifo\.mp4: not a regular file \(a FIFO\)"),
        "track-fifo-in-bag-folder": (["track", str(d / "fifobag"), "--out", str(d / "t2")],
                                     r"x\.mcap: not a regular file \(a FIFO\)"),
        "track-poses-fifo": (["track", video, "--out", str(d / "t3"), "--camera", good_cam,
                              "--poses", fifo], r"fifo: not a regular file \(a FIFO\)"),
        # URDFs that parsed into a wrong tree: two parents, a loop, a joint without an axis
        "urdf-two-parents": (["detect", img, "--camera", good_cam, "--urdf", urdf("u2p.urdf", (
            '<joint name="j1" type="fixed"><parent link="base_link"/>'
            '<child link="camera_optical_frame"/></joint><joint name="j2" type="fixed">'
            '<parent link="b"/><child link="camera_optical_frame"/></joint>'))],
            r"u2p\.urdf: joint j2: not a valid URDF: link 'camera_optical_frame' is the child of "
            r"two joints"),
        "urdf-loop": (["detect", img, "--camera", good_cam, "--urdf", urdf("uloop.urdf", (
            '<joint name="j1" type="fixed"><parent link="b"/><child link="camera_optical_frame"/>'
            '</joint><joint name="j2" type="fixed"><parent link="camera_optical_frame"/>'
            '<child link="b"/></joint>'))], r"uloop\.urdf: not a valid URDF: the joints form a loop"),
        "urdf-zero-axis": (["detect", img, "--camera", good_cam, "--urdf", urdf("uaxis.urdf", (
            '<joint name="j" type="revolute"><parent link="base_link"/>'
            '<child link="camera_optical_frame"/><axis xyz="0 0 0"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'))],
            r"uaxis\.urdf: joint j: not a valid URDF: joint 'j' has no axis direction"),
        "urdf-nan-origin": (["detect", img, "--camera", good_cam, "--urdf", urdf("unan.urdf", (
            '<joint name="j" type="fixed"><parent link="base_link"/>'
            '<child link="camera_optical_frame"/><origin xyz="nan 0 0.5"/></joint>'))],
            r"unan\.urdf: .*NaN"),
        "track-poses-deep-json": (["track", video, "--out", str(d / "t4"), "--camera", good_cam,
                                   "--poses", deep], r"deep\.jsonl:1: not valid JSON \(nested"),
    }


def _round2_ok_cases(d, write, cam_pose):
    """Cases whose honest answer is exit 0: (argv, what the output must show)."""
    line = {"image": "img0.png", "camera_info": "camera_info.yaml", "camera_pose": cam_pose}
    bom = write("bom.jsonl", "\ufeff" + json.dumps(line) + "\n")
    stamps = write("stamps.jsonl", json.dumps({**line, "stamp": "x"}) + "\n")
    # a JPEG whose EXIF says "rotate 90°": the sensor's pixels are what the camera file
    # calibrates; the gray read (detect) rotated it and refused what --draw accepted
    tiff = (b"II*\x00" + struct.pack("<I", 8) + struct.pack("<H", 1)
            + struct.pack("<HHII", 0x0112, 3, 1, 6) + struct.pack("<I", 0))
    app1 = b"\xff\xe1" + struct.pack(">H", 2 + 6 + len(tiff)) + b"Exif\x00\x00" + tiff
    jpg = cv2.imencode(".jpg", cv2.imread(str(d / "img0.png")))[1].tobytes()
    exif = write("exif6.jpg", jpg[:2] + app1 + jpg[2:])
    return {
        "exif-rotated-jpeg": (["detect", exif, "--camera", str(d / "camera_info.yaml"),
                               "--camera-pose", " ".join(repr(float(v)) for v in
                                                         cam_pose["xyz"] + cam_pose["quat_xyzw"])],
                              ["stdout", "1 detection"]),
        # a line nested 100000 deep in a track manifest: that frame's error record (the
        # RecursionError escaped as a traceback)
        "track-manifest-deep-json": (["track", str(d / "deep.jsonl"), "--out",
                                      str(d / "deep_out")],
                                     ["deep_out/frames.jsonl", "not valid JSON (nested too"]),
        # a BOM (Windows editors): --batch reads it as score does, not as an error line
        "bom-manifest": (["detect", "--batch", bom, "--out", str(d / "bom_out.jsonl"),
                          "--no-timing", "--jobs", "1", "--method", "baseline"],
                         ["bom_out.jsonl", "detections"]),
        # a stamp that is no number: that frame's error record, stamp null (the record
        # writer refused NaN and the command died)
        "track-stamp-text": (["track", stamps, "--out", str(d / "tr_out")],
                             ["tr_out/frames.jsonl", "stamp: expected seconds"]),
    }


CASE_NAMES = [
    "nested-lists", "nested-flow-maps", "nested-block-maps", "alias-bomb-K", "alias-bomb-dist",
    "alias-only", "50MB-unused-list", "50MB-comments", "1e6-distortion", "2e5-distortion",
    "python-tag", "duplicate-key", "singular-R", "focal-1e300", "width-1e9", "non-utf8-camera",
    "camera-pose-1e300", "camera-pose-nan", "fifo-camera", "dev-zero-camera", "dir-camera",
    "loop-camera", "dev-zero-image", "fifo-image", "loop-image", "missing-image",
    "dev-zero-urdf", "fifo-urdf", "dir-urdf", "urdf-entities", "dev-zero-manifest",
    "fifo-manifest", "png-20000", "png-20000-camera-20000", "jpeg-60000", "png-header-only",
    "random-bytes-image", "model-thickness-negative", "model-absurd-size",
    "ontology-alias-bomb", "ontology-nested", "ontology-cycle", "ontology-height-of-object",
    "ontology-unknown-entity", "ontology-non-utf8", "ontology-negative-tolerance",
    # round 2
    "draw-over-image", "draw-over-hardlink", "draw-over-camera", "draw-bad-extension",
    "draw-missing-folder", "draw-directory", "search-draw-over-image", "show-out-over-image",
    "camera-1x1", "focal-1e-9", "camera-pose-empty", "search-no-targets", "show-fraction-0",
    "show-fraction-nan", "bench-frames-0", "bench-out-file", "experiment-unknown-method",
    "score-gt-list", "score-gt-fifo", "score-angle-text", "score-detection-not-mapping",
    "measure-wall-gt-bad-json", "measure-wall-gt-fifo", "measure-wall-binary-manifest",
    "measure-wall-gt-no-pose", "track-out-over-source", "track-fifo-video",
    "track-fifo-in-bag-folder", "track-poses-fifo", "track-poses-deep-json",
    "urdf-two-parents", "urdf-loop", "urdf-zero-axis", "urdf-nan-origin"]


@pytest.mark.parametrize("name", CASE_NAMES)
def test_hostile_case_is_one_line_exit_2(hostile, name):
    _d, cases, results, _ = hostile
    _argv, match = cases[name]
    r = results[name]
    lines = r["stderr"].strip().splitlines()
    assert r["rc"] == 2, r["stderr"][-2000:]
    assert "Traceback" not in r["stderr"] and "Warning" not in r["stderr"]
    assert len(lines) == 1, lines
    assert lines[0].startswith("bpcsp: error: ")
    assert re.search(match, lines[0]), lines[0]
    assert r["seconds"] < 2.0, f"{name}: {r['seconds']:.2f} s"
    # the runner's peak so far: a case that compiles a numba kernel on a cold cache
    # (a fresh install) peaks at ~650 MB in LLVM; a decompression bomb would be GBs
    assert r["peak_rss_mb"] < 900, f"{name}: peak RSS {r['peak_rss_mb']:.0f} MB"


def test_no_case_modified_an_input(hostile):
    """Every file that existed before the cases ran is byte-identical after them (an
    output aimed at an input is refused, never written)."""
    d = hostile[0]
    assert json.loads((d / "changed.json").read_text()) == []


@pytest.mark.parametrize("name", ["bom-manifest", "track-stamp-text", "exif-rotated-jpeg",
                                  "track-manifest-deep-json"])
def test_hostile_case_with_an_honest_empty_answer(hostile, name):
    d, _cases, results, _ = hostile
    r = results[name]
    out_name, expect = json.loads((d / "ok_cases.json").read_text())[name]
    assert r["rc"] == 0, r["stderr"][-2000:]
    assert "Traceback" not in r["stderr"]
    if out_name == "stdout":
        assert expect in r["stdout"], r["stdout"]
        return
    recs = [json.loads(s) for s in (d / out_name).read_text().splitlines()]
    assert len(recs) == 1
    if name == "bom-manifest":
        assert "error" not in recs[0] and isinstance(recs[0]["detections"], list), recs[0]
    elif name == "track-manifest-deep-json":
        assert expect in recs[0]["error"], recs[0]
    else:
        assert recs[0]["stamp"] is None and expect in recs[0]["error"], recs[0]


def test_the_good_files_still_work(hostile):
    """The same runner on the good camera file and image: exit 0 (the cases above fail for
    their own reason, not because the fixture is broken)."""
    d, _cases, _results, detect = hostile
    (d / "good.json").write_text(json.dumps([["good", detect()]]))
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    subprocess.run([sys.executable, str(ROOT / "tests" / "_hostile_runner.py"),
                    str(d / "good.json"), str(d / "good_out.json")], check=True, env=env,
                   timeout=300)
    r = json.loads((d / "good_out.json").read_text())["good"]
    assert r["rc"] == 0, r["stderr"]
    assert "1 detection" in r["stdout"]


def _cli(argv, cwd, limit=int(1.5 * GB), timeout=60):
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "bpcsp.cli", *argv], capture_output=True,
                       text=True, env=env, cwd=cwd, preexec_fn=_limit(limit), timeout=timeout)
    return p, time.perf_counter() - t


def test_whole_process_fifo_device_and_bomb(hostile):
    """As separate processes: a FIFO manifest does not block, /dev/zero as the image is not
    read, and the 20000x20000 PNG is refused on its header under a 1 GB limit.  Each takes
    no longer than a trivial error (a missing camera file) plus 1.5 s: the process start
    alone is several seconds on a loaded machine, so the floor is measured in this run."""
    d, cases, _results, detect = hostile
    floor_p, floor = _cli(detect(str(d / "absent.yaml")), d, limit=GB)
    assert floor_p.returncode == 2, floor_p.stderr
    for name in ("fifo-manifest", "dev-zero-image", "png-20000", "alias-bomb-K"):
        argv, match = cases[name]
        p, seconds = _cli(argv, d, limit=GB)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and re.search(match, lines[0]), p.stderr
        # a loaded machine stretches every process alike: the bound scales with the floor
        assert seconds < max(floor + 1.5, 1.5 * floor), \
            f"{name}: {seconds:.1f} s (floor {floor:.1f} s)"
