"""measure-wall --search: the default search with the detected wall and with the true
wall given, against the renderer's ground truth."""

from __future__ import annotations

import io

import pytest

from bpcsp.cli import main
from bpcsp.errors import InputError
from bpcsp.evaluate import search_with_true_wall
from bpcsp.synth import write_dataset


@pytest.fixture(scope="module")
def walls(tmp_path_factory):
    # wall variants and a bare floor: the true wall is the renderer's where there is one
    return write_dataset(tmp_path_factory.mktemp("oracle"), seed=71,
                         scenarios=("wall-nobase", "wall-darkwall", "nowall-floor"),
                         angles=(0, 45), distances=(1.5, 2.0), per_position=1,
                         progress=False)


def test_the_true_wall_puts_the_cover_within_the_strict_bound(walls):
    out = io.StringIO()
    r = search_with_true_wall(walls, out=out)
    rows = r["rows"]
    # the bare floors carry no target: only the 8 wall-variant images are searched
    assert len(rows) == 8 and {row["scenario"] for row in rows} == {"wall-nobase",
                                                                  "wall-darkwall"}
    true_tp = sum(row["true"][0] for row in rows)
    true_strict = sum(row["true"][1] for row in rows)
    # with the first level perfect, a plain cover at 0/45 degrees and 1.5-2 m is found
    # and placed within 2 cm / 2 degrees (on 60 wall-variant images: 100 % / 98.3 %)
    assert true_tp == 8 and true_strict >= 7, rows
    assert not any(row["true"][2] for row in rows)
    # every miss is sorted into exactly one kind
    missed = {row["image"] for row in rows if not row["detected"][0]}
    assert missed == set(r["wall_misses"]) | (set(r["sensing_misses"]) & missed)
    text = out.getvalue()
    assert "detected wall" in text and "true wall" in text and text.count("\n") >= 4


def test_the_command_prints_both_tables(walls, capsys):
    assert main(["measure-wall", str(walls.parent), "--search"]) == 0
    text = capsys.readouterr().out
    assert "within 2 cm" in text and "misses only with the detected wall" in text


def test_a_missing_manifest_is_named(tmp_path):
    with pytest.raises(InputError, match="no such manifest"):
        search_with_true_wall(tmp_path / "none")
