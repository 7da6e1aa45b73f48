"""The one manifest reader (bpcsp.io.read_manifest): batch (marks bad lines) and scorer (raises)."""

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bpcsp.errors import InputError
from bpcsp.io import MANIFEST_ERROR_KEY, manifest_error, read_jsonl, read_manifest

_keys = st.text(alphabet="abcdefgh_", min_size=1, max_size=6)
_values = st.one_of(st.integers(-5, 5), st.floats(allow_nan=False, allow_infinity=False),
                    st.text(max_size=8), st.booleans(), st.none())
_objects = st.dictionaries(_keys, _values, max_size=4)


@settings(max_examples=60, deadline=None)
@given(objs=st.lists(_objects, max_size=8), bad=st.lists(st.booleans(), max_size=8))
def test_lenient_keeps_order_and_marks_bad_lines_with_their_number(tmp_path_factory, objs, bad):
    path = tmp_path_factory.mktemp("m") / "manifest.jsonl"
    lines, want = [], []
    for i, obj in enumerate(objs):
        if i < len(bad) and bad[i]:
            lines.append("{not json")
            want.append(("bad", len(lines)))
        else:
            lines.append(json.dumps(obj))
            want.append(("ok", obj))
        lines.append("   ")                         # blank lines are skipped, but counted
    path.write_text("\n".join(lines) + "\n")
    got = read_manifest(path)
    assert len(got) == len(want)
    for entry, (kind, value) in zip(got, want):
        if kind == "ok":
            assert manifest_error(entry) is None
            assert entry == value
        else:
            msg = manifest_error(entry)
            assert msg is not None and msg.startswith(f"{path}:{value}: not valid JSON")
            assert entry["_line"] == value


def test_lenient_passes_non_objects_through(tmp_path):
    path = tmp_path / "m.jsonl"
    path.write_text('{"image": "a.png"}\n[1, 2]\n"x"\r\n\n{"image": "a.png"}\n')
    assert read_manifest(path) == [{"image": "a.png"}, [1, 2], "x", {"image": "a.png"}]


@pytest.mark.parametrize("text, match", [
    ('{"image": "a.png", "ground_truth": "a.json"}\n{oops\n', "line 2 is not valid JSON"),
    ('[1]\n', "line 1 is not a JSON object"),
    ('{"image": "a.png"}\n', "ground_truth: line 1: expected a string"),
    ('{"image": 3, "ground_truth": "a.json"}\n', "image: line 1: expected a string"),
    ('{"image": "a.png", "ground_truth": "a.json"}\n\n{"image": "a.png", "ground_truth": "b"}\n',
     "line 3: image 'a.png' listed twice"),
])
def test_strict_raises_naming_file_line_and_key(tmp_path, text, match):
    path = tmp_path / "m.jsonl"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as info:
        read_manifest(path, strict=True, require=("image", "ground_truth"))
    assert str(path) in str(info.value)


def test_strict_accepts_a_good_manifest(tmp_path):
    path = tmp_path / "m.jsonl"
    rows = [{"image": f"{i}.png", "ground_truth": f"{i}.json", "angle_deg": i} for i in range(3)]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert read_manifest(path, strict=True, require=("image", "ground_truth")) == rows
    assert read_manifest(path) == rows


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read manifest"):
        read_manifest(tmp_path / "nope.jsonl")
    with pytest.raises(InputError, match="cannot read file"):
        list(read_jsonl(tmp_path / "nope.jsonl"))


def test_batch_and_scorer_use_this_reader():
    import bpcsp.evaluate._scoring as scoring
    import bpcsp.search as search

    assert search.read_manifest is read_manifest
    assert scoring.read_manifest is read_manifest and scoring.read_jsonl is read_jsonl
    assert MANIFEST_ERROR_KEY == "_error"


def test_batch_reports_bad_lines_in_place(tmp_path):
    from bpcsp.search import run_batch

    path = tmp_path / "m.jsonl"
    path.write_text('not json\n[1]\n{"image": "x.png"}\n')
    out = list(run_batch(read_manifest(path), tmp_path, timing=False))
    assert out == [{"image": None, "error": f"{path}:1: not valid JSON (Expecting value)"},
                   {"image": None, "error": "expected a JSON object, got a list [1]"},
                   {"image": "x.png", "error": "camera_info: missing key"}]
