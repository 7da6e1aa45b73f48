"""ObjectModel: bundled models, unit conversion, and bad model files."""

import textwrap

import numpy as np
import pytest

from bpcsp.errors import InputError
from bpcsp.model import ObjectModel, list_models, model_path
from bpcsp.units import parse_angle, parse_length

from bpcsp.units import INCH


def write(tmp_path, text, name="model.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


# ---------------------------------------------------------------------------------------
# bundled models
# ---------------------------------------------------------------------------------------

def assert_in_wall_parallel_plane(m):
    """All points share one x: the front face (x = 0) or, for a rectangle given
    ``at: back``, the outline on the wall (x = -thickness)."""
    x = m.points[:, 0]
    np.testing.assert_array_equal(x, x[0])
    assert x[0] == 0.0 or x[0] == pytest.approx(-m.thickness, abs=1e-15)


def test_rectangle_lies_in_x0_plane():
    m = ObjectModel.from_dict({"name": "r", "rectangle": {"width": "3 in",
                                                          "height": "4.75 in"}})
    np.testing.assert_array_equal(m.points[:, 0], 0.0)
    np.testing.assert_allclose(m.points, [[0, -1.5 * INCH, 2.375 * INCH],
                                          [0, 1.5 * INCH, 2.375 * INCH],
                                          [0, 1.5 * INCH, -2.375 * INCH],
                                          [0, -1.5 * INCH, -2.375 * INCH]], atol=1e-15)


def test_bundled_models_listed():
    assert {"outlet_cover", "switch_plate"} <= set(list_models())


def test_outlet_cover():
    m = ObjectModel.load("outlet_cover")
    assert m.name == "outlet_cover"
    assert m.point_names == ("top_left", "top_right", "bottom_right", "bottom_left")
    assert m.points.shape == (4, 3)
    np.testing.assert_allclose(m.size, [0.0, 0.0762, 0.12065], atol=1e-12)
    np.testing.assert_allclose(m.size[1:], [3 * INCH, 4.75 * INCH], atol=1e-12)
    assert_in_wall_parallel_plane(m)
    np.testing.assert_allclose(m.points.mean(0)[1:], 0.0, atol=1e-15)  # centred in Y, Z
    tl = m.points[m.point_names.index("top_left")]
    assert tl[1] < 0 and tl[2] > 0  # top_left at -Y, +Z
    np.testing.assert_allclose(tl[1:], [-0.0381, 0.060325], atol=1e-12)
    br = m.points[m.point_names.index("bottom_right")]
    assert br[1] > 0 and br[2] < 0
    # a closed loop of four edges: two widths, two heights
    assert m.edges.shape == (4, 2)
    np.testing.assert_allclose(sorted(m.edge_lengths), [0.0762, 0.0762, 0.12065, 0.12065])
    assert m.thickness == pytest.approx(0.006)
    assert m.radius == pytest.approx(np.sqrt(0.0381 ** 2 + 0.060325 ** 2 + tl[0] ** 2))
    assert "sockets" in m.appearance
    assert m.source.endswith("outlet_cover.yaml")
    assert "3.00 in x 4.75 in" in repr(m)


def test_switch_plate():
    m = ObjectModel.load("switch_plate")
    np.testing.assert_allclose(m.size[1:], [2.75 * INCH, 4.5 * INCH], atol=1e-12)
    np.testing.assert_allclose(m.size[1:], [0.06985, 0.1143], atol=1e-12)
    assert_in_wall_parallel_plane(m)


def test_load_by_path_equals_load_by_name():
    by_name = ObjectModel.load("outlet_cover")
    by_path = ObjectModel.load(model_path("outlet_cover"))
    np.testing.assert_array_equal(by_name.points, by_path.points)
    np.testing.assert_array_equal(by_name.edges, by_path.edges)


def test_model_arrays_read_only():
    m = ObjectModel.load("outlet_cover")
    with pytest.raises(ValueError, match="read-only"):
        m.points[0, 0] = 1.0


def test_unknown_bundled_model():
    with pytest.raises(InputError, match=r"model: unknown model 'toaster'; bundled models: "
                                         r".*outlet_cover"):
        ObjectModel.load("toaster")


# ---------------------------------------------------------------------------------------
# units
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("width, height", [
    ("76.2 mm", "120.65 mm"),
    ("7.62 cm", "12.065cm"),
    ("3 in", "4.75 in"),
    ("0.25 ft", "0.3958333333333333 ft"),
    ("0.0762 m", "0.12065 m"),
    ("3in", "+4.75 in"),
])
def test_rectangle_units_convert(tmp_path, width, height):
    path = write(tmp_path, f"""\
        name: plate
        rectangle: {{width: {width}, height: {height}}}
        """)
    m = ObjectModel.load(path)
    expected_h = 0.12065 if "ft" not in height else 0.3958333333333333 * 0.3048
    np.testing.assert_allclose(m.size[1:], [0.0762, expected_h], rtol=1e-12)


@pytest.mark.parametrize("unit, scale", [("mm", 1e-3), ("cm", 1e-2), ("in", INCH),
                                         ("ft", 0.3048), ("m", 1.0)])
def test_default_unit_for_bare_numbers(tmp_path, unit, scale):
    path = write(tmp_path, f"""\
        units: {unit}
        points:
          a: [0, -2, 1]
          b: [0, 2, 1]
          c: [0, 2, -1]
        edges: [[a, b], [b, c], [c, a]]
        thickness: 0.5
        """)
    m = ObjectModel.load(path)
    assert m.name == "model"  # defaults to the file stem
    np.testing.assert_allclose(m.points, np.array([[0, -2, 1], [0, 2, 1], [0, 2, -1]]) * scale)
    assert m.thickness == pytest.approx(0.5 * scale)
    np.testing.assert_array_equal(m.edges, [[0, 1], [1, 2], [2, 0]])


def test_mixed_units_and_index_edges(tmp_path):
    path = write(tmp_path, """\
        name: tri
        units: cm
        points:
          - [0, 10 mm, 1 in]
          - [0, 1 ft, 0]
          - [0, 0, 0]
        edges: [[0, 1], [1, 2], [2, 0]]
        """)
    m = ObjectModel.load(path)
    np.testing.assert_allclose(m.points, [[0, 0.01, INCH], [0, 0.3048, 0], [0, 0, 0]])
    assert m.point_names == ("p0", "p1", "p2")


@pytest.mark.parametrize("text, expected", [
    ("12 in", 0.3048), ("3 mm", 0.003), ("-2.5cm", -0.025), ("1e3 mm", 1.0), (".5 m", 0.5),
    (2, 2.0),
])
def test_parse_length(text, expected):
    assert parse_length(text, default_unit="m") == pytest.approx(expected)


@pytest.mark.parametrize("value, kwargs, match", [
    ("3 furlongs", {}, r"len: unknown unit 'furlongs'; expected one of m, cm, mm, in, ft"),
    (3.0, {}, r"len: 3.0 has no unit"),
    ("3", {}, r"len: '3' has no unit"),
    ("three in", {}, r"len: expected '<number> <unit>', got 'three in'"),
    (True, {"default_unit": "m"}, r"len: expected a quantity, got True"),
    ([1], {"default_unit": "m"}, r"len: expected a quantity, got list"),
    ("1e400 m", {}, r"len: not finite"),
])
def test_parse_length_bad(value, kwargs, match):
    with pytest.raises(InputError, match=match):
        parse_length(value, source=None, field="len", **kwargs)


def test_parse_angle():
    assert parse_angle("15 deg") == pytest.approx(np.radians(15))
    assert parse_angle("0.5 rad") == 0.5
    with pytest.raises(InputError, match=r"tilt: unknown unit 'in'"):
        parse_angle("3 in", field="tilt")


# ---------------------------------------------------------------------------------------
# bad model files: InputError naming the file and the field
# ---------------------------------------------------------------------------------------

_POINTS = textwrap.dedent("""\
    units: in
    points:
      a: [0, -1, 1]
      b: [0, 1, 1]
      c: [0, 1, -1]
      d: [0, -1, -1]
    """)

BAD_MODELS = [
    pytest.param("rectangle: {width: 3 furlongs, height: 4 in}\n",
                 r"rectangle\.width: unknown unit 'furlongs'", id="unknown-unit-value"),
    pytest.param("units: furlongs\nrectangle: {width: 3, height: 4}\n",
                 r"units: unknown unit 'furlongs'", id="unknown-default-unit"),
    pytest.param(_POINTS + "edges: [[0, 1], [1, 7]]\n",
                 r"edges\[1\]: point index 7 out of range 0\.\.3", id="index-out-of-range"),
    pytest.param(_POINTS + "edges: [[0, 1], [-1, 2]]\n",
                 r"edges\[1\]: point index -1 out of range", id="negative-index"),
    pytest.param(_POINTS + "edges: [[a, b], [b, e]]\n",
                 r"edges\[1\]: unknown point 'e'; points: a, b, c, d", id="unknown-point"),
    pytest.param(_POINTS + "edges: [[a, b, c]]\n",
                 r"edges\[0\]: expected a pair of points", id="edge-not-a-pair"),
    pytest.param(_POINTS + "edges: [[a, 1.5]]\n",
                 r"edges\[0\]: expected a point name or index, got 1\.5", id="edge-float"),
    pytest.param(_POINTS + "edges: [[a, a]]\n",
                 r"edges: an edge joins a point to itself", id="self-edge"),
    pytest.param(_POINTS + "edges: []\n",
                 r"edges: a model needs at least one edge", id="no-edges"),
    pytest.param(_POINTS, r"edges: missing key", id="missing-edges"),
    pytest.param("points:\n  a: [0 m, 0 m, 0 m]\n  b: [0 m, 1 in, 0 m]\n  c: [0 m, 2 in, 0 m]\n"
                 "edges: [[a, b], [b, c]]\n",
                 r"points: degenerate shape: all points lie on one line", id="collinear"),
    pytest.param("units: m\npoints:\n  a: [0, 0, 0]\n  b: [0, 0, 0]\n  c: [0, 1 in, 0]\n"
                 "edges: [[a, b], [b, c]]\n",
                 r"edges: an edge has zero length", id="coincident-points"),
    pytest.param("rectangle: {width: 0 in, height: 4 in}\n",
                 r"rectangle: degenerate shape: width and height must be positive.*zero area",
                 id="zero-width"),
    pytest.param("rectangle: {width: 3 in, height: -4 in}\n",
                 r"rectangle: degenerate shape", id="negative-height"),
    pytest.param("rectangle: {width: 3 in}\n",
                 r"rectangle: expected \{width: <length>, height: <length>",
                 id="rectangle-missing-height"),
    pytest.param("rectangle: {width: 3 in, height: 4 in}\ncolour: white\n",
                 r"colour: unknown key\(s\) colour; expected appearance", id="unknown-key"),
    pytest.param("rectangle: {width: 3 in, height: 4 in}\n" + _POINTS,
                 r"rectangle: give exactly one of 'rectangle' or 'points'", id="both-shapes"),
    pytest.param("name: empty\n", r"points: give exactly one of", id="no-shape"),
    pytest.param("rectangle: {width: 3 in, height: 4 in}\nedges: [[0, 1]]\n",
                 r"edges: 'edges' is implied by 'rectangle'", id="rectangle-with-edges"),
    pytest.param("points:\n  a: [0, 1 in]\nedges: []\n",
                 r"points\.a: expected \[x, y, z\], got \[0, '1 in'\]", id="point-two-coords"),
    pytest.param("points:\n  a: [0, 0, 1]\n  b: [0, 1 in, 0]\nedges: [[a, b]]\n",
                 r"points\.a: 1 has no unit", id="bare-number-no-unit"),
    pytest.param("points: 5\nedges: []\n",
                 r"points: expected a mapping name: \[x, y, z\] or a list", id="points-scalar"),
    pytest.param("name: 7\nrectangle: {width: 3 in, height: 4 in}\n",
                 r"name: expected a non-empty string", id="name-not-string"),
    pytest.param("rectangle: {width: 3 in, height: 4 in}\nthickness: 2 parsecs\n",
                 r"thickness: unknown unit 'parsecs'", id="thickness-unit"),
    pytest.param("rectangle: {width: 3 in, height: 4 in}\nappearance: [1, 2]\n",
                 r"appearance: expected a mapping", id="appearance-not-mapping"),
    pytest.param("rectangle: {width: 3 in, height: [4 in\n",
                 r"not valid YAML", id="unparsable-yaml"),
    pytest.param("- just\n- a list\n",
                 r"expected a mapping at the top level, got list", id="not-a-mapping"),
]


@pytest.mark.parametrize("text, match", BAD_MODELS)
def test_bad_model_file(tmp_path, text, match):
    path = write(tmp_path, text, name="bad_model.yaml")
    with pytest.raises(InputError, match=r"bad_model\.yaml: " + match) as info:
        ObjectModel.load(path)
    assert info.value.source == str(path)


def test_missing_model_file(tmp_path):
    path = tmp_path / "nowhere.yaml"
    with pytest.raises(InputError, match=r"nowhere\.yaml: cannot read file"):
        ObjectModel.load(path)


def test_from_dict_without_source_names_the_field():
    with pytest.raises(InputError, match=r"^rectangle\.width: unknown unit 'furlongs'"):
        ObjectModel.from_dict({"name": "x", "rectangle": {"width": "3 furlongs",
                                                          "height": "1 in"}})
