"""The params argument: None, dict, JSON string, path; validation messages name the field."""

import json
from collections import OrderedDict

import numpy as np
import pytest

import slidercrank as sc

PAPER = {
    "kind": "slider_crank",
    "mechanism": {"m1": 0.232, "m2": 0.332, "m3": 0.600, "r": 0.030, "l": 0.217},
    "motor": {"kt": 0.5652, "jm": 6.7e-5, "bm": 1.43e-2},
    "load": {"f_b": 0.100, "f_e": 0.0},
    "g": 9.81,
}

SHORT = dict(t_end=0.2)


def assert_same_run(a, b):
    for key in ("t", "theta", "omega", "alpha", "iq", "x_b", "v_b"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_paper_params_are_the_papers():
    p = sc.paper_params()
    assert p == PAPER
    assert list(p) == ["kind", "mechanism", "motor", "load", "g"]  # the JSON key order
    p["g"] = 1.0
    assert sc.paper_params()["g"] == 9.81  # a fresh dict each call


def test_shipped_json_is_the_paper(repo):
    assert json.loads((repo / "data" / "paper_params.json").read_text()) == PAPER


@pytest.mark.parametrize(
    "params",
    [
        pytest.param(PAPER, id="dict"),
        pytest.param(json.dumps(PAPER), id="json-string"),
        pytest.param(OrderedDict(PAPER), id="mapping"),
        pytest.param({**PAPER, "kind": "slider_crank"}, id="explicit-kind"),
        pytest.param({**PAPER, "effects": {}}, id="no-effects"),
    ],
)
def test_equivalent_params_give_the_default_run(params, paper_run):
    assert_same_run(sc.simulate(params), paper_run)


def test_params_file(repo, paper_run):
    assert_same_run(sc.simulate(repo / "data" / "paper_params.json"), paper_run)


def test_numpy_and_int_values_are_numbers(paper):
    paper["g"] = np.float64(9.81)
    paper["load"]["f_e"] = 0  # an int
    paper["mechanism"]["l"] = np.float32(0.217)
    run = sc.simulate(paper, **SHORT)
    assert run["theta"].shape == (201,)


def test_the_encoder_zero_shifts_the_reading_only(paper):
    plain = sc.simulate(paper, **SHORT)
    paper["theta_offset"] = 0.1
    read = sc.simulate(paper, **SHORT)
    np.testing.assert_array_equal(read["theta"], plain["theta"] + 0.1)
    for key in ("omega", "alpha", "x_b", "v_b"):
        np.testing.assert_array_equal(read[key], plain[key], err_msg=key)
    assert sc.check_params(paper)["theta_offset"] == 0.1
    paper["theta_offset"] = 4.0
    with pytest.raises(ValueError, match="theta_offset"):
        sc.check_params(paper)


def test_params_change_the_run(paper):
    paper["motor"]["kt"] *= 2
    faster = sc.simulate(paper, **SHORT)
    assert faster["theta"][-1] > sc.simulate(**SHORT)["theta"][-1]


def test_rod_not_longer_than_crank_is_rejected(paper):
    paper["mechanism"]["l"] = paper["mechanism"]["r"]
    with pytest.raises(ValueError, match=r"mechanism\.l"):
        sc.simulate(paper)
    paper["mechanism"]["l"] = 0.01
    with pytest.raises(ValueError, match=r"mechanism\.l.*greater than r"):
        sc.simulate(json.dumps(paper))


@pytest.mark.parametrize(
    "edit, pattern",
    [
        (lambda p: p["mechanism"].update(m4=1.0), r"unknown field `m4`"),
        (lambda p: p.update(gravity=9.81), r"unknown field `gravity`"),
        (lambda p: p["motor"].pop("kt"), r"missing field `kt`"),
        (lambda p: p["mechanism"].update(m2=-0.1), r"mechanism\.m2.*negative"),
        (lambda p: p["mechanism"].update(r=0.0), r"mechanism\.r"),
        (lambda p: p["motor"].update(bm=-1.0), r"motor\.bm"),
        (lambda p: p.update(g=float("nan")), r"`g`.*finite"),
        (lambda p: p["load"].update(f_b=float("inf")), r"`load\.f_b`.*finite"),
        (lambda p: p["mechanism"].update(l="long"), r"invalid type: string"),
        (lambda p: p.update(kind="four_bar"), r"four_bar"),
    ],
)
def test_invalid_params_raise_value_error_naming_the_field(paper, edit, pattern):
    edit(paper)
    with pytest.raises(ValueError, match=pattern):
        sc.simulate(paper)


def test_invalid_json_text():
    with pytest.raises(ValueError, match=r"parameters JSON.*line 1"):
        sc.simulate("{not json")
    with pytest.raises(ValueError, match=r"parameters JSON"):
        sc.simulate("[1, 2]")


@pytest.mark.parametrize("params", [42, 1.5, b"{}", [PAPER], object()])
def test_wrong_params_type_is_a_type_error(params):
    with pytest.raises(TypeError, match="params"):
        sc.simulate(params)


def test_unconvertible_values_are_type_errors(paper):
    paper["g"] = {9.81}
    with pytest.raises(TypeError, match=r"`g` is a set"):
        sc.simulate(paper)
    paper["g"] = 9.81
    paper["motor"] = {1: 2}
    with pytest.raises(TypeError, match="keys must be strings"):
        sc.simulate(paper)


def test_self_referencing_dict_does_not_crash():
    loop = {}
    loop["mechanism"] = loop
    with pytest.raises(ValueError, match="nesting"):
        sc.simulate(loop)


def test_missing_params_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.json"):
        sc.simulate(tmp_path / "nope.json")


def test_params_file_errors_name_the_file(tmp_path, paper):
    paper["mechanism"]["l"] = 0.01
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(paper))
    with pytest.raises(ValueError, match=r"bad\.json.*mechanism\.l"):
        sc.simulate(path)


def test_json_text_reads_floats_exactly(paper):
    # repr() of this float has 17 significant digits; serde_json's fast path misreads it.
    paper["motor"]["kt"] = 0.42753451286971084
    from_dict = sc.simulate(paper, t_end=0.01)
    from_text = sc.simulate(json.dumps(paper), t_end=0.01)
    np.testing.assert_array_equal(from_text["theta"], from_dict["theta"])
