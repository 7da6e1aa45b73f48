"""Tests of ``bpcsp bench`` (bpcsp.evaluate._bench, _linemod): structure only.

No timed assertions: the benchmark is the place for numbers.  What is checked: every
stage is present with a positive ratio to the floor, the JSON round-trips, the
scaling study's pair counts follow L*N - 1 and C(L,2)*N^2 exactly for controlled
inputs, the peers report TP/FP/strict/time, and LINE-2D skips cleanly without
cv2.linemod.
"""

from __future__ import annotations

import argparse
import json
import math

import cv2
import numpy as np
import pytest

from bpcsp import InputError
from bpcsp.engine import prime, thesis_pose_samples
from bpcsp.evaluate import _bench, _linemod
from bpcsp.cli.bench import register as add_bench_parser
from bpcsp.cli.bench import run as bench_main
from bpcsp.evaluate._bench import (BENCH_STAGES, BENCH_TARGETS,
                                   bench_markdown, controlled_features, floor_ms,
                                   protocol_frames, run_bench, run_peers, run_scaling)
from bpcsp.model import ObjectModel
from bpcsp.synth import default_camera

from _scenes import camera_pose, draw_quads, outlet_pose

STAGE_KEYS = [k for k, _ in BENCH_STAGES]


@pytest.fixture(scope="module")
def frames_dir(tmp_path_factory):
    """One rendered protocol frame (easy, 0 deg, 1.5 m), cached for the module."""
    d = tmp_path_factory.mktemp("bench-frames")
    protocol_frames(1, data_dir=d)
    return d


@pytest.fixture(scope="module")
def bench(frames_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench-out") / "bench.json"
    res = run_bench(frames=1, sizes=(20, 60), data_dir=frames_dir, repeats=1, warmup=0,
                    json_out=out, pin=False)
    return res, out


@pytest.fixture(scope="module")
def small_primed():
    cam, cib = default_camera(), camera_pose()
    model = ObjectModel.load("outlet_cover")
    primed = prime(model, cam, cib, thesis_pose_samples(cib)[::11])
    assert len(primed) >= 5
    return primed


# ----------------------------------------------------------------------------- frames


def test_protocol_frames_cycle_the_protocol(frames_dir):
    base, lines = protocol_frames(1, data_dir=frames_dir)
    assert base == frames_dir
    assert [ln["image"] for ln in lines] == ["easy/easy_a00_d1.50_r00.png"]
    assert (frames_dir / lines[0]["image"]).exists()
    assert (frames_dir / lines[0]["ground_truth"]).exists()
    assert (frames_dir / "bench-manifest.jsonl").exists()


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_protocol_frames_rejects_bad_counts(bad, tmp_path):
    with pytest.raises(InputError, match="positive number of frames"):
        protocol_frames(bad, data_dir=tmp_path)


def test_floor_times_give_wall_and_cpu_milliseconds():
    from bpcsp.evaluate._bench import floor_times

    img = np.random.default_rng(0).integers(0, 255, (480, 640), dtype=np.uint8)
    old = cv2.getNumThreads()
    cv2.setNumThreads(1)    # as bench runs it: OpenCV's own threads would add CPU time
    try:
        runs = [floor_times(img) for _ in range(5)]
    finally:
        cv2.setNumThreads(old)
    # one busy thread: its CPU time is positive and not (much) above its wall time (the
    # process's CPU clock also counts any other thread of the test process: the quietest
    # of five calls)
    assert all(w > 0 and c > 0 for w, c in runs)
    assert min(c - 1.5 * w for w, c in runs) <= 1.0, runs


def test_floor_is_positive_milliseconds():
    img = np.zeros((480, 640, 3), np.uint8)
    cv2.rectangle(img, (100, 100), (200, 220), (255, 255, 255), -1)
    ms = floor_ms(img)
    assert ms > 0 and math.isfinite(ms)


# ----------------------------------------------------------------------------- stage bench


def test_bench_has_every_stage_with_positive_ratios(bench):
    res, _ = bench
    assert res["floor"]["median_ms"] > 0
    assert res["floor"]["n"] >= 2
    assert [r["requested"] for r in res["sizes"]] == [20, 60]
    for row in res["sizes"]:
        assert row["backprojections"] == row["requested"]
        assert set(STAGE_KEYS) <= set(row["stages"])
        for k in STAGE_KEYS:
            st = row["stages"][k]
            assert st["median_ms"] > 0, k
            assert st["ratio"] > 0, k
            assert st["ratio"] == pytest.approx(st["median_ms"] / res["floor"]["median_ms"])
        assert row["sense"]["ratio"] > 0 and row["prime"]["ratio"] > 0
        assert row["counts"]["backprojections"] == row["requested"]
    e = res["end_to_end"]
    for k in ("total", "read", "setup", "prime", "sense", "write"):
        assert e["components"][k]["ratio"] is not None and e["components"][k]["ratio"] >= 0
    assert e["components"]["total"]["ratio"] > 0
    assert not e["errors"]
    # the wall detector, and beside it on the frame halved (search_scale 0.5)
    for key in ("wall", "wall_half"):
        w = res[key]
        assert w["median_ms"] > 0 and w["frames"] == 1, key
        assert w["ratio"] == pytest.approx(w["median_ms"] / res["floor"]["median_ms"])


def test_bench_header_names_machine_and_libraries(bench):
    res, _ = bench
    m = res["machine"]
    assert m["cpu"] and m["python"]
    for lib in ("numpy", "scipy", "opencv", "bpcsp"):
        assert m["libraries"][lib]
    assert m["threads"]["cv2_threads"] == 1
    md = bench_markdown(res)
    assert m["cpu"] in md and "numpy" in md and "floor" in md


def test_bench_targets_are_judged_with_notes(bench):
    res, _ = bench
    ids = [t["id"] for t in res["targets"]]
    assert ids == [t["id"] for t in BENCH_TARGETS]
    by_id = {t["id"]: t for t in res["targets"]}
    # 110 and 2000 were not among the sizes of this run: not measured, not failed
    assert by_id["sense-110"]["met"] is None
    assert by_id["end-to-end"]["met"] in (True, False)
    for t in res["targets"]:
        if t["met"] is False:
            assert t["note"].startswith("held back by ")


def test_bench_json_round_trips(bench):
    res, path = bench
    loaded = json.loads(path.read_text())
    assert loaded == res
    assert json.loads(json.dumps(res, allow_nan=False)) == res


def test_bench_markdown_lists_stages_and_targets(bench):
    res, _ = bench
    md = bench_markdown(res)
    for _, label in BENCH_STAGES:
        assert f"| {label} |" in md
    assert "## Targets" in md and "sense() total" in md and "detect --batch" in md


def test_bench_hotspots_are_per_stage(bench):
    res, _ = bench
    hs = res["hotspots"]
    assert {"sense-20", "sense-60", "prime-60", "end-to-end"} <= set(hs)
    top = hs["sense-20"]["top"]
    assert top and all(r["self_ms"] >= 0 for r in top)
    feats = hs["sense-20"]["by_stage"]["features"]
    assert feats and any("_edges.py" in r["function"] or "Canny" in r["function"]
                         for r in feats)


# ----------------------------------------------------------------------------- scaling


def test_controlled_features_give_every_bp_feature_n_candidates(small_primed):
    from bpcsp.features._matching import WAVE1, similarity

    imf = controlled_features(small_primed, 7, rng=np.random.default_rng(1))
    bp = small_primed.bp_features
    _, ok = similarity(bp.x[:, None], bp.y[:, None], bp.length[:, None], bp.angle[:, None],
                       imf.x[None], imf.y[None], imf.length[None], imf.angle[None], WAVE1)
    assert ok.sum(1).min() >= 7


def test_scaling_pair_counts_follow_the_closed_forms(small_primed, tmp_path):
    ns = (2, 3, 6)
    res = run_scaling(ns, primed=small_primed, image_features=None,
                      floor_image=np.zeros((480, 640, 3), np.uint8), repeats=1, warmup=0,
                      out_dir=tmp_path, pin=False)
    nb, L = len(small_primed), len(small_primed.model.edges)
    assert res["L"] == L == 4
    rows = {(r["mode"], r["N"]): r for r in res["rows"]}
    for n in ns:
        so, ex = rows["second-order", n], rows["exhaustive", n]
        assert so["pairs_examined"] == nb * (L * n - 1)
        assert ex["pairs_examined"] == nb * math.comb(L, 2) * n * n
        assert so["exact"] and ex["exact"]
        assert so["pairs_examined_per_bp"] == L * n - 1
        assert ex["pairs_examined_per_bp"] == math.comb(L, 2) * n * n
    assert res["exponents"]["exhaustive"]["pairs_examined"] == pytest.approx(2.0)
    assert 0.9 < res["exponents"]["second-order"]["pairs_examined"] < 1.2
    pr = res["pair_ratio"]
    assert (pr["second_order_per_bp"], pr["exhaustive_per_bp"]) == (39, 600)  # thesis 4.3.3
    assert pr["thesis"]["second_order_per_bp"] == 39
    assert (tmp_path / "scaling.png").stat().st_size > 0
    md = _bench.scaling_markdown(res)
    assert "L·N−1" in md and "C(L,2)·N²" in md
    assert json.loads(json.dumps(res, allow_nan=False)) == res


# ----------------------------------------------------------------------------- peers


def test_peers_report_rates_and_times(frames_dir):
    res = run_peers(frames=1, data_dir=frames_dir, methods=("priming", "baseline"), pin=False)
    for m in ("priming", "baseline"):
        s = res["methods"][m]
        assert s["frames"] == 1
        for k in ("tp_rate", "fp_rate", "strict_rate"):
            assert 0.0 <= s[k] <= 1.0
        assert s["total_ratio"] > 0
    if _linemod.linemod_available():
        assert "line2d" in res["methods"] and "line2d-top1" in res["methods"]
    else:
        assert "line2d" not in res["methods"]
        assert any("opencv-contrib-python-headless" in n for n in res["skipped"])
    md = _bench.peers_markdown(res)
    assert "| priming |" in md and "| baseline |" in md
    assert json.loads(json.dumps(res, allow_nan=False)) == res


def test_line2d_skips_cleanly_without_linemod(monkeypatch, frames_dir):
    monkeypatch.setattr(_linemod, "linemod_available", lambda: False)
    cam, cib = default_camera(), camera_pose()
    with pytest.raises(_linemod.LinemodUnavailable, match="opencv-contrib-python-headless"):
        _linemod.Line2D(ObjectModel.load("outlet_cover"), cam, cib, thesis_pose_samples(cib))
    res = run_peers(frames=1, data_dir=frames_dir, methods=("baseline",), pin=False)
    assert set(res["methods"]) == {"baseline"}
    assert res["skipped"] and "LINE-2D skipped" in res["skipped"][0]


@pytest.mark.skipif(not _linemod.linemod_available(),
                    reason="cv2.linemod needs opencv-contrib-python-headless")
def test_line2d_finds_a_rendered_cover():
    cam, cib = default_camera(), camera_pose()
    model = ObjectModel.load("outlet_cover")
    truth = outlet_pose(1.25, 0.0, cib)
    samples = thesis_pose_samples(cib)
    img = draw_quads(cam, cib, [(truth, (3 * 0.0254, 4.75 * 0.0254), 220)], background=90)
    lm = _linemod.Line2D(model, cam, cib, samples).train()
    assert lm.n_templates > 0
    dets, ms = lm.detect(img)
    assert ms > 0 and dets
    best = np.array(dets[0]["xyz"])
    assert np.linalg.norm(best - truth.xyz) < 0.3


# ----------------------------------------------------------------------------- CLI


def test_add_bench_parser_and_bench_main(frames_dir, tmp_path, capsys):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="command")
    add_bench_parser(sub)
    args = ap.parse_args(["bench", "--frames", "1", "--json", str(tmp_path / "b.json"),
                          "--out", str(tmp_path / "out"), "--data", str(frames_dir),
                          "--sizes", "20", "--repeats", "1", "--no-pin", "--no-process"])
    assert args.func is bench_main
    assert args.scaling is False and args.peers is False
    assert bench_main(args) == 0
    printed = capsys.readouterr().out
    assert "# bpcsp bench" in printed
    data = json.loads((tmp_path / "b.json").read_text())
    assert data["sizes"][0]["requested"] == 20
    assert (tmp_path / "out" / "bench.md").read_text().startswith("# bpcsp bench")
    assert json.loads((tmp_path / "out" / "bench.json").read_text()) == data


def test_bench_main_rejects_bad_sizes(tmp_path):
    ns = argparse.Namespace(sizes="a,b", out=str(tmp_path))
    with pytest.raises(InputError, match="--sizes"):
        bench_main(ns)


def test_default_method_reports_the_line_sensing_stages(bench):
    """The default method senses on the wall's line: the bench reports the line
    sensor's stages (not bottom-up sense()'s zeros) and the verification."""
    from bpcsp.detectors import LINE_STAGES

    res, _ = bench
    e = res["end_to_end"]
    assert e["method"] == "default"
    assert "verify" in e["components"]
    line = {k: v for k, v in e["stages"].items() if v.get("line")}
    assert set(line) == {k for k, _ in LINE_STAGES}
    assert line["line_coarse"]["median_ms"] > 0 and line["line_coarse"]["frames"] == 1
    md = bench_markdown(res)
    assert "Line sensing stages inside sense" in md
    assert "coarse scan" in md
    # the same frames in CPU time, over the floor's CPU time of the same loop
    cpu = e["cpu"]
    assert cpu["median_ms"] > 0 and cpu["floor_ms"] > 0
    assert cpu["ratio"] == pytest.approx(cpu["median_ms"] / cpu["floor_ms"])
    assert "In CPU time" in md


@pytest.mark.slow
def test_whole_process_figure(frames_dir):
    """detect --batch in a subprocess: start-up from an empty manifest, per frame the
    rest over the lines; a moving manifest builds a Detector per line."""
    from bpcsp.evaluate._bench_process import (process_manifests, process_markdown,
                                               run_process_bench)

    base, lines = protocol_frames(1, data_dir=frames_dir)
    floors = []
    proc = run_process_bench(base, lines, repeats=1, copies=3, methods=(None,),
                             floor_fn=lambda: floors.append(1.0))
    assert proc["startup_ms"] > 0 and len(floors) == 4      # empty, moving x 2, tripod
    kinds = {(r["method"], r["kind"]) for r in proc["rows"]}
    assert kinds == {("default", "moving"), ("default", "tripod")}
    for r in proc["rows"]:
        assert r["lines"] == 3 and r["total_ms"] > 0
        assert r["per_frame_ms"] == pytest.approx((r["total_ms"] - proc["startup_ms"]) / 3)
    # the run splits into start-up + first-frame extra + lines x steady, both lengths
    mv = next(r for r in proc["rows"] if r["kind"] == "moving")
    assert mv["short_lines"] == 1 and mv["steady_ms"] is not None
    assert mv["steady_ms"] == pytest.approx((mv["total_ms"] - mv["short_total_ms"]) / 2)
    for n, total in ((1, mv["short_total_ms"]), (3, mv["total_ms"])):
        assert proc["startup_ms"] + mv["first_frame_extra_ms"] + n * mv["steady_ms"] == \
            pytest.approx(total)
    md = "\n".join(process_markdown(proc, 2.0))
    assert "whole process" in md and "| default | moving" in md
    assert "steady per frame" in md and "First-frame extra" in md
    # CPU time beside the wall clock: a child process's user + system time
    assert proc["startup_cpu_ms"] > 0 and mv["cpu_ms"] > 0
    assert mv["cpu_steady_ms"] == pytest.approx((mv["cpu_ms"] - mv["short_cpu_ms"]) / 2)
    assert "CPU time" in md
    # the moving copies differ in pose beyond the Detector cache's tolerance
    m = process_manifests(base, lines, 2)
    rows = [json.loads(x) for x in m["moving"][0].read_text().splitlines()]
    assert rows[1]["camera_pose"]["xyz"][0] == pytest.approx(
        rows[0]["camera_pose"]["xyz"][0] + 1e-3)
    assert m["empty"][1] == 0 and m["empty"][0].read_text() == ""
