"""detect --batch never loses or destroys data (issue 12): bad lines of any JSON type
become error records, --out never overwrites an input, an existing output needs
--resume or --force, and a batch killed at random points and resumed gives the same
bytes as an uninterrupted --no-timing run, leaving no process behind."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from _scenes import camera_pose, outlet_pose, write_scene_set
from bpcsp.cli import main

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """Six rendered images, their camera file, and a 24-line manifest (each image 4x)."""
    d = tmp_path_factory.mktemp("resume")
    cib = camera_pose()
    poses = [outlet_pose(1.5 + 0.2 * k, [0, 30, -30][k % 3], cib) for k in range(6)]
    lines = write_scene_set(d, poses, range(6))
    (d / "manifest.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines * 4))
    # long enough that six rounds of "a few records and up to 0.2 s" cannot finish it on
    # a fast machine (the baseline runs ~100 lines a second there)
    (d / "long.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines * 80))
    refs = {}
    for name in ("manifest", "long"):
        ref = d / f"reference-{name}.jsonl"
        assert main(["detect", "--batch", str(d / f"{name}.jsonl"), "--out", str(ref),
                     "--method", "baseline", "--no-timing"]) == 0
        refs[name] = ref.read_bytes()
    return d, lines, refs["manifest"]


def _batch(d, out, *extra, manifest="manifest.jsonl"):
    return main(["detect", "--batch", str(d / manifest), "--out", str(out), "--method",
                 "baseline", "--no-timing", *extra])


# --------------------------------------------------------------------------------------
# bad lines
# --------------------------------------------------------------------------------------
def test_bad_lines_of_every_json_type_become_error_records(scene, tmp_path, capsys):
    d, lines, _ = scene
    good = lines[0]
    pose = good["camera_pose"]
    bad = [
        ("42", r"expected a JSON object, got int 42"),
        ("null", r"expected a JSON object, got null"),
        ('"a string"', r"expected a JSON object, got str"),
        ("[1, 2]", r"expected a JSON object, got a list"),
        (json.dumps({**good, "image": 123}), r"image: expected a non-empty string, got int"),
        (json.dumps({**good, "camera_pose": None}), r"camera_pose: expected an object"),
        (json.dumps({**good, "camera_pose": {**pose, "xyz": 5}}),
         r"camera_pose\.xyz: expected a list of 3 numbers, got int 5"),
        (json.dumps({**good, "camera_pose": {**pose, "xyz": [1, "a", 2]}}),
         r"camera_pose\.xyz: expected a number, got str"),
        (json.dumps({**good, "camera_pose": {**pose, "xyz": [1e300, 0, 0]}}),
         r"camera_pose\.xyz: absurd camera position"),
        (json.dumps({**good, "target": ["outlet"]}), r"target: expected a non-empty string"),
        (json.dumps({**good, "camera_info": {"a": 1}}), r"camera_info: expected a non-empty"),
        (json.dumps({k: v for k, v in good.items() if k != "camera_pose"}),
         r"camera_pose: missing key"),
        ("{not json", r"not valid JSON"),
        ("[" * 100000, r"not valid JSON"),
        ('{"image": NaN}', r"not valid JSON"),
    ]
    raw = [json.dumps(good)]
    for text, _ in bad:
        raw += [text, json.dumps(lines[1])]
    manifest = d / "m.jsonl"
    manifest.write_bytes(("\n".join(raw) + "\n").encode() + b'{"image": "\xff"}\n')
    out = tmp_path / "out.jsonl"
    code = main(["detect", "--batch", str(manifest), "--out", str(out), "--method",
                 "baseline", "--no-timing"])
    err = capsys.readouterr()
    assert code == 0, err
    recs = [json.loads(x) for x in out.read_text().splitlines()]
    assert len(recs) == len(raw) + 1
    for k, rec in enumerate(recs[:-1]):
        if k % 2 == 0:                        # the good lines, in order
            assert "error" not in rec and len(rec["detections"]) == 1, rec
            assert rec["image"] == (good if k == 0 else lines[1])["image"]
        else:
            match = bad[k // 2][1]
            assert re.fullmatch(rf"{re.escape(str(manifest))}:{k + 1}: .*", rec["error"]), rec
            assert re.search(match, rec["error"]), (match, rec["error"])
            assert rec["image"] is None or isinstance(rec["image"], str)
    assert re.search(r"m\.jsonl:\d+: not UTF-8", recs[-1]["error"])
    assert f"{len(raw) + 1} images, {len(bad) + 1} errors" in err.out


# --------------------------------------------------------------------------------------
# inputs are never overwritten; an existing output needs --resume or --force
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("target", ["manifest", "symlink", "hardlink", "image", "camera_info",
                                    "image-symlink"])
def test_out_that_is_an_input_is_refused(scene, tmp_path, capsys, target):
    d, lines, _ = scene
    work = tmp_path / "w"
    work.mkdir()
    for name in ("manifest.jsonl", "camera_info.yaml", "img0.png", "img1.png", "img2.png",
                 "img3.png", "img4.png", "img5.png"):
        (work / name).write_bytes((d / name).read_bytes())
    out = {"manifest": work / "manifest.jsonl", "image": work / "img2.png",
           "camera_info": work / "camera_info.yaml"}.get(target)
    if target == "symlink":
        out = work / "link.jsonl"
        out.symlink_to(work / "manifest.jsonl")
    elif target == "hardlink":
        out = work / "hard.jsonl"
        os.link(work / "manifest.jsonl", out)
    elif target == "image-symlink":
        out = work / "pic.jsonl"
        out.symlink_to("img3.png")
    before = {p.name: p.read_bytes() for p in work.iterdir() if not p.is_symlink()}
    for extra in ((), ("--force",), ("--resume",)):
        code = _batch(work, out, *extra)
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, err
        assert re.search(r"--out is (the manifest|the image|the camera_info|an input)", err[0])
    assert {p.name: p.read_bytes() for p in work.iterdir() if not p.is_symlink()} == before


def test_existing_output_needs_resume_or_force(scene, tmp_path, capsys):
    d, _, ref = scene
    out = tmp_path / "out.jsonl"
    out.write_text("precious\n")
    assert _batch(d, out) == 2
    assert "output exists; --resume continues it, --force replaces it" in capsys.readouterr().err
    assert out.read_text() == "precious\n"
    assert _batch(d, out, "--resume") == 2              # not a bpcsp output: kept
    assert "not a bpcsp output record" in capsys.readouterr().err
    assert out.read_text() == "precious\n"
    assert _batch(d, out, "--force") == 0
    assert out.read_bytes() == ref


def test_resume_refuses_the_output_of_another_manifest(scene, tmp_path, capsys):
    d, lines, ref = scene
    out = tmp_path / "out.jsonl"
    first = ref.splitlines(keepends=True)
    out.write_bytes(first[1] + first[0])                # lines out of order
    assert _batch(d, out, "--resume") == 2
    assert re.search(r"line 1 is for image 'img1\.png' but .*manifest\.jsonl:1 is 'img0\.png'",
                     capsys.readouterr().err)


@pytest.mark.parametrize("cut", [0, 1, 2, 17])
def test_resume_cuts_a_torn_line_and_completes(scene, tmp_path, capsys, cut):
    d, _, ref = scene
    out = tmp_path / "out.jsonl"
    keep = b"".join(ref.splitlines(keepends=True)[:cut])
    nxt = ref.splitlines(keepends=True)[cut]
    out.write_bytes(keep + nxt[: len(nxt) // 2])        # a torn last line
    assert _batch(d, out, "--resume") == 0
    assert out.read_bytes() == ref
    if cut:
        assert f"({cut} kept from the earlier run)" in capsys.readouterr().out
    assert _batch(d, out, "--resume") == 0              # resuming a finished file: no-op
    assert out.read_bytes() == ref


# --------------------------------------------------------------------------------------
# kills
# --------------------------------------------------------------------------------------
def _descendants(pid: int) -> set[int]:
    """All processes below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            children.setdefault(ppid, []).append(int(entry))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")                       # a zombie has exited


def _sigint_default():
    # a test run started in the background of a non-interactive shell inherits SIGINT
    # ignored, and Python then installs no KeyboardInterrupt handler: give the child the
    # default disposition, as a terminal would
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(d, out, jobs, *extra, manifest="manifest.jsonl"):
    return subprocess.Popen(
        [sys.executable, "-m", "bpcsp.cli", "detect", "--batch", str(d / manifest),
         "--out", str(out), "--method", "baseline", "--no-timing", "--jobs", str(jobs),
         *extra], env=ENV, cwd=d, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=_sigint_default)


def _lines(path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except OSError:
        return 0


def _wait_for_lines(proc, out, n, timeout=120):
    t = time.monotonic()
    while _lines(out) < n and proc.poll() is None and time.monotonic() - t < timeout:
        time.sleep(0.02)


def _assert_no_process_left(kids, timeout=15.0):
    t = time.monotonic()
    while any(_alive(k) for k in kids) and time.monotonic() - t < timeout:
        time.sleep(0.1)
    left = [k for k in kids if _alive(k)]
    assert not left, [Path(f"/proc/{k}/cmdline").read_bytes()[:120] for k in left]


@pytest.mark.parametrize("jobs", [pytest.param(1, marks=pytest.mark.slow), 2])
def test_sigkill_at_random_points_then_resume_six_times(scene, tmp_path, jobs):
    """Six runs in a row, each SIGKILLed at a random point (after a random number of new
    records, plus a random delay), each resuming the last: the final file equals the
    uninterrupted run byte for byte; after every kill no process of the run is left."""
    d, _, _ = scene
    ref = (d / "reference-long.jsonl").read_bytes()     # 480 lines
    total = ref.count(b"\n")
    out = tmp_path / "out.jsonl"
    rng = np.random.default_rng(12 + jobs)
    kills = 0
    for round_ in range(6):      # each round a process start: ~5 s of the suite
        start_lines = _lines(out)
        proc = _start(d, out, jobs, *(("--resume",) if out.exists() else ()),
                      manifest="long.jsonl")
        target = start_lines + int(rng.integers(0, 4))
        _wait_for_lines(proc, out, target)
        time.sleep(float(rng.uniform(0.0, 0.2)))
        kids = _descendants(proc.pid)
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait(timeout=60)
        proc.stdout.close(), proc.stderr.close()
        _assert_no_process_left(kids)
        data = out.read_bytes() if out.exists() else b""
        done = data[: data.rfind(b"\n") + 1]
        assert ref.startswith(done), f"round {round_}: not a prefix of the reference"
    proc = _start(d, out, jobs, "--resume", manifest="long.jsonl")
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert out.read_bytes() == ref
    assert kills >= 5, f"only {kills} of 6 runs were killed before finishing ({total} lines)"


@pytest.mark.parametrize("sig, code", [pytest.param(signal.SIGTERM, 143, marks=pytest.mark.slow),
                                       (signal.SIGINT, 130),
                                       pytest.param(signal.SIGHUP, 129,   # the terminal closed
                                                    marks=pytest.mark.slow)])
def test_sigterm_and_sigint_stop_the_workers_and_leave_a_resumable_file(scene, tmp_path, sig,
                                                                        code):
    d, _, _ = scene
    ref = (d / "reference-long.jsonl").read_bytes()   # long: still running when signalled
    out = tmp_path / "out.jsonl"
    proc = _start(d, out, 2, manifest="long.jsonl")
    _wait_for_lines(proc, out, 2)
    kids = _descendants(proc.pid)
    assert proc.poll() is None, "finished before the signal"
    proc.send_signal(sig)
    _stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    if sig in (signal.SIGTERM, signal.SIGHUP):
        assert re.search(r"bpcsp: terminated: \d+ records in .*; --resume continues", stderr)
    _assert_no_process_left(kids)
    data = out.read_bytes()
    assert data.endswith(b"\n") and ref.startswith(data)
    assert _batch(d, out, "--resume", manifest="long.jsonl") == 0
    assert out.read_bytes() == ref
