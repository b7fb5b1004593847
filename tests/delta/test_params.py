"""DeltaParams: built-in sets, validation, JSON round trip, vector conversion."""

import json

import numpy as np
import pytest

from delta import DeltaParams, InvalidParamsError
from delta.table import table1_text


def test_table1_values_in_si():
    t = DeltaParams.table1()
    assert t.a[0] == pytest.approx(0.5008946)
    assert t.b[2] == pytest.approx(1.001284)
    assert np.rad2deg(t.theta0[1]) == pytest.approx(0.8440)
    # H and phi stay nominal in Table 1.
    assert np.allclose(t.H, 0.21) and np.allclose(t.phi, DeltaParams.nominal().phi)


def test_fields_are_read_only():
    p = DeltaParams.nominal()
    with pytest.raises(ValueError, match="read-only"):
        p.a[0] = 1.0
    with pytest.raises(AttributeError):
        p.a = np.ones(3)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"a": [0.5, -0.5, 0.5]}, r"a\[1\] = -0.5 m must lie in \[0.001, 10"),
        # Degenerate geometry (issue 12): collapsed legs, coincident legs, H - h <= 0.
        ({"a": [0.5, 1e-9, 0.5]}, r"a\[1\] = 1e-09 m must lie in .*collapsed leg"),
        ({"phi": [0.0, 0.0, 0.0]}, r"legs 0 and 1 are 0 deg apart"),
        ({"phi": [-3.1, 0.0, 3.1]}, r"legs 0 and 2 are 4.77 deg apart"),  # across the +-pi wrap
        ({"phi": [0.0, 120.0, 240.0]}, r"phi\[1\] = 120.0 rad exceeds one turn.*not degrees"),
        ({"h": [0.05, 0.21, 0.05]}, r"H\[1\] - h\[1\] = 0 m must be at least 0.001 m"),
        ({"b": [1.0, 1.0, 1000.0]}, r"b\[2\] = 1000.0 m must lie in"),
        ({"h": [0.05, 0.05]}, r"h must have shape \(3,\)"),
        ({"theta0": [0.0, np.nan, 0.0]}, "theta0 must be finite"),
        ({"theta0": [0.0, 0.0, 30.0]}, r"theta0\[2\] = 30.0 rad exceeds"),
        ({"b": [0.6, 1.0, 1.0]}, r"b\[0\] = 0.6 m must exceed \|H \+ a - h\| = 0.66"),
        ({"H": "abc"}, "H must be 3 numbers"),
    ],
)
def test_invalid_sets_are_refused_naming_field_and_bound(change, message):
    with pytest.raises(InvalidParamsError, match=message):
        DeltaParams.nominal().replace(**change)


def test_unknown_field_refused():
    with pytest.raises(InvalidParamsError, match="unknown parameter field"):
        DeltaParams.nominal().replace(c=[1, 2, 3])


def test_json_round_trip(tmp_path):
    path = tmp_path / "robot.json"
    DeltaParams.table1().to_json(path)
    data = json.loads(path.read_text())
    assert sorted(data) == sorted(["a", "b", "h", "theta0", "H", "phi"])
    assert DeltaParams.from_json(path).allclose(DeltaParams.table1(), atol=0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{not json", "is not valid JSON"),
        ('{"a": [0.5, 0.5, 0.5]}', r"missing \['b', 'h', 'theta0', 'H', 'phi'\]"),
        ("[1, 2]", "must be a JSON object"),
        (
            '{"a": [0.5,0.5,0.5], "b": [1,1,1], "h": [0.05,0.05,0.05], "theta0": [0,0,NaN],'
            ' "H": [0.21,0.21,0.21], "phi": [0,2.0944,4.1888]}',
            "NaN is not allowed",
        ),
    ],
)
def test_bad_files_refused(tmp_path, text, message):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(InvalidParamsError, match=message):
        DeltaParams.from_json(path)


def test_missing_file_refused(tmp_path):
    with pytest.raises(InvalidParamsError, match="cannot read parameter file"):
        DeltaParams.from_json(tmp_path / "nope.json")


def test_vector_round_trip_is_leg_major():
    t = DeltaParams.table1()
    v = t.to_vector()
    assert DeltaParams.vector_names()[:5] == ["a1", "b1", "h1", "theta01", "a2"]
    assert v[1] == t.b[0] and v[4] == t.a[1]
    assert DeltaParams.nominal().with_vector(v).allclose(t, atol=0)
    with pytest.raises(InvalidParamsError, match=r"shape \(6,\)"):
        t.with_vector(np.zeros(5), free=("a", "b"))
    with pytest.raises(InvalidParamsError, match="free fields must be distinct"):
        t.to_vector(free=("a", "a"))


def test_table1_text_has_mm_and_degrees():
    text = table1_text({"nominal": DeltaParams.nominal(), "calibrated": DeltaParams.table1()},
                       p0={"calibrated": np.array([0.005310396, 0.000316592, 0.743740498])})
    assert "| a_i [mm] | 500.0000 |" in text
    assert "0.9362" in text and "743.7405" in text
