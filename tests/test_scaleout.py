"""detect --batch on a process pool and on a Dask LocalCluster: same output, in order."""

from __future__ import annotations

import json

import pytest

from _scenes import camera_pose, outlet_pose, write_scene_set
from bpcsp.search import run_batch


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    cib = camera_pose()
    poses = [outlet_pose(1.4 + 0.2 * k, [0, 30, -30][k % 3], cib) for k in range(6)]
    lines = write_scene_set(d, poses, range(6), prefix="i")
    lines.insert(3, {"image": "missing.png", "camera_info": "camera_info.yaml",
                     "camera_pose": lines[0]["camera_pose"]})
    return d, lines


def _dump(records):
    return "".join(json.dumps(r) + "\n" for r in records)


def test_process_pool_equals_single_process(manifest):
    d, lines = manifest
    one = _dump(run_batch(lines, d, timing=False, chunk=2))
    two = _dump(run_batch(lines, d, jobs=2, timing=False, chunk=2))
    assert one == two
    recs = [json.loads(x) for x in one.splitlines()]
    assert [r["image"] for r in recs] == [x["image"] for x in lines]
    ok = [r for r in recs if "error" not in r]
    assert "error" in recs[3] and len(ok) == 6 and all(len(r["detections"]) == 1 for r in ok)


def test_dask_local_cluster_equals_single_process(manifest):
    distributed = pytest.importorskip("dask.distributed")
    d, lines = manifest
    one = _dump(run_batch(lines, d, timing=False, chunk=3))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        via_dask = _dump(run_batch(lines, d, timing=False, chunk=3, scheduler=client))
    assert via_dask == one

