"""measure-wall --records: the wall each record's search bound, against the renderer's."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from bpcsp.cli import main
from bpcsp.errors import InputError
from bpcsp.evaluate import measure_bound_wall
from bpcsp.geometry import Pose
from bpcsp.synth import write_dataset


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("bound"), seed=73,
                         scenarios=("wall-darkwall", "nowall-floor"), angles=(0, 45),
                         distances=(1.5,), per_position=1, progress=False)


def _records(manifest, shift_m=(), wall_on_floor=()):
    """One record per image: the true wall (moved ``shift_m[image]`` along its normal)
    as the bound wall; a bare floor's only when listed in ``wall_on_floor``."""
    root = manifest.parent
    out = []
    for line in manifest.read_text().splitlines():
        m = json.loads(line)
        gt = json.loads((root / m["ground_truth"]).read_text())
        dets = []
        w = gt.get("wall")
        if w is not None or m["image"] in wall_on_floor:
            w = w or {"xyz": [2.0, 0.0, 0.0], "quat_xyzw": [0.0, 0.0, 1.0, 0.0]}
            p = Pose(w["xyz"], w["quat_xyzw"])
            n = p.rotation.as_matrix()[:, 0]
            xyz = (np.asarray(p.xyz) + dict(shift_m).get(m["image"], 0.0) * n).tolist()
            dets.append({"entity": "wall", "frame": "base_link", "xyz": xyz,
                         "quat_xyzw": list(w["quat_xyzw"]), "accepted_because": "test"})
        out.append({"image": m["image"], "detections": dets})
    return out, [m["image"] for m in map(json.loads, manifest.read_text().splitlines())]


def _write(tmp_path, recs):
    path = tmp_path / "out.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    return path


def test_true_walls_count_and_a_moved_one_does_not(data, tmp_path):
    recs, images = _records(data)
    walls = [i for i in images if i.startswith("wall-")]
    floors = [i for i in images if i.startswith("nowall-")]
    r = measure_bound_wall(data, _write(tmp_path, recs), out=io.StringIO())
    assert r["n"] == len(walls) == 2 and r["n_ok"] == 2 and r["no_wall"] == dict(n=2, n_false=0)
    # 3 cm off the plane: beyond the 2 cm tolerance; a bare floor given a wall
    recs, _ = _records(data, shift_m={walls[0]: 0.03}, wall_on_floor={floors[1]})
    out = io.StringIO()
    r = measure_bound_wall(data, _write(tmp_path, recs), out=out)
    assert r["n_ok"] == 1 and r["no_wall"]["n_false"] == 1
    text = out.getvalue()
    assert f"miss {walls[0]}" in text and f"false wall {floors[1]}" in text


def test_a_missing_record_names_the_image(data, tmp_path):
    recs, images = _records(data)
    with pytest.raises(InputError, match="no record for"):
        measure_bound_wall(data, _write(tmp_path, recs[1:]), out=io.StringIO())


def test_the_command_scores_the_records(data, tmp_path, capsys):
    recs, _ = _records(data)
    assert main(["measure-wall", str(data.parent), "--records",
                 str(_write(tmp_path, recs))]) == 0
    assert "bound walls within 2 cm" in capsys.readouterr().out


def test_an_error_record_counts_as_no_wall(data, tmp_path):
    """A line detect --batch could not read ({"image", "error"}) is a wall not found,
    not the end of the measurement (review)."""
    recs, images = _records(data)
    walls = [i for i in images if i.startswith("wall-")]
    recs = [{"image": r["image"], "error": "cannot read file"} if r["image"] == walls[0]
            else r for r in recs]
    r = measure_bound_wall(data, _write(tmp_path, recs), out=io.StringIO())
    assert r["n"] == 2 and r["n_ok"] == 1


def test_a_bad_search_scale_in_the_environment_exits_2(monkeypatch, tmp_path, capsys):
    from bpcsp.detectors import wall as _wall

    monkeypatch.setenv("BPCSP_WALL_SEARCH_SCALE", "0.3")
    monkeypatch.setattr(_wall, "_DEFAULT_PARAMS", [])
    man = tmp_path / "m.jsonl"
    man.write_text("")
    assert main(["detect", "--batch", str(man), "--out", str(tmp_path / "o.jsonl")]) == 2
    assert "BPCSP_WALL_SEARCH_SCALE" in capsys.readouterr().err
