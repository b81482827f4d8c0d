"""Invalid inputs and options raise ValueError naming them; wrong types raise TypeError; a run
that fails numerically raises SimulationError. Nothing crashes the interpreter."""

import math

import pytest

import slidercrank as sc


@pytest.mark.parametrize(
    "spec, pattern",
    [
        ("bogus", r"input spec `bogus`.*PROFILE:PARAMETERS"),
        ("ramp:1", r"unknown profile `ramp`"),
        ("const:abc", r"`abc` is not a number"),
        ("const:nan", r"not finite"),
        ("sine:amp=0.2", r"missing required key `freq`"),
        ("csv:", r"input spec"),
    ],
)
def test_bad_input_spec(spec, pattern):
    with pytest.raises(ValueError, match=pattern):
        sc.simulate(input=spec)


def test_missing_csv_input_names_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="absent.csv"):
        sc.simulate(input=f"csv:{tmp_path / 'absent.csv'}")


def test_malformed_csv_input(tmp_path):
    table = tmp_path / "bad.csv"
    table.write_text("t,iq\n0,0.1\n0,0.2\n")
    with pytest.raises(ValueError, match=r"bad\.csv line 3.*strictly increasing"):
        sc.simulate(input=f"csv:{table}")


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(dt=0.0), r"`dt` = 0"),
        (dict(dt=-0.001), r"`dt`"),
        (dict(dt=math.nan), r"`dt`"),
        (dict(dt=3.0), r"`dt`.*must not exceed t_end"),
        (dict(t_end=0.0), r"`t_end`"),
        (dict(t_end=-1.0), r"`t_end`"),
        (dict(t_end=math.inf), r"`t_end`"),
        (dict(t_end=1e12), r"`dt`.*1e8 samples"),
        (dict(theta0=math.nan), r"`theta0`"),
        (dict(omega0=math.inf), r"`omega0`"),
        (dict(method="euler"), r"`method`"),
        (dict(method="RK4"), r"`method`"),
        (dict(method="adaptive", rtol=0.0), r"`rtol`"),
        (dict(method="adaptive", rtol=1.5), r"`rtol`"),
        (dict(method="adaptive", atol=-1e-9), r"`atol`"),
        (dict(method="adaptive", atol=math.nan), r"`atol`"),
        (dict(steps_per_sample=0), r"`steps_per_sample` = 0"),
        (dict(steps_per_sample=-2), r"`steps_per_sample` = -2"),
        (dict(steps_per_sample=2**40), r"`steps_per_sample`"),
        (dict(fb_reading="viscous"), r"`fb_reading`"),
    ],
)
def test_bad_options_raise_value_error_naming_them(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        sc.simulate(**kwargs)


def test_options_of_the_other_method_are_ignored():
    sc.simulate(t_end=0.01, method="rk4", rtol=5.0, atol=-1.0)
    sc.simulate(t_end=0.01, method="adaptive", steps_per_sample=0)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(input=0.4),
        dict(input=None),
        dict(t_end="2"),
        dict(dt=None),
        dict(method=1),
        dict(rtol="tight"),
        dict(atol="x"),
        dict(steps_per_sample=1.5),
        dict(steps_per_sample="2"),
        dict(theta0=[0.0]),
        dict(fb_reading=None),
    ],
)
def test_wrong_types_raise_type_error(kwargs):
    with pytest.raises(TypeError):
        sc.simulate(**kwargs)


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="t_final"):
        sc.simulate(t_final=1.0)


def test_exploding_run_raises_simulation_error(paper):
    # (a kt of 1e300 or a current of 1e300 A is refused as implausible since issue 16; a
    # current at the spec's bound, 1e9 A, still explodes the state; RK4 refuses the first step
    # that turns the crank over a radian)
    with pytest.raises(sc.SimulationError, match="cannot resolve the motion.*rad in one step"):
        sc.simulate(paper, input="const:1e9")
    assert issubclass(sc.SimulationError, RuntimeError)
    assert not issubclass(sc.SimulationError, ValueError)


def test_numpy_scalars_are_accepted_as_options():
    np = pytest.importorskip("numpy")
    run = sc.simulate(t_end=np.float64(0.1), dt=np.float32(0.01), steps_per_sample=np.int64(2))
    assert run["t"].shape == (11,)
