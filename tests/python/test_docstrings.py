"""Every public name has a numpydoc docstring of its own, which help() and Jupyter's `?` show:
a summary, Parameters (when it takes any), Returns (when it returns something) and Examples
(the examples run as doctests: `pytest --doctest-modules --pyargs slidercrank`, in
scripts/test-all.sh). Public methods of the public classes too; properties have a docstring."""

import inspect
import re
import typing

import pytest

import slidercrank as sc
from slidercrank import fleet, plot

#: Names in `slidercrank.__all__` that are type aliases or constants, which carry no docstring
#: of their own (their documentation is in slidercrank/_types.py and the guide).
NOT_DOCUMENTABLE = {"FloatArray", "ParamsDict", "ParamsLike", "TraceLike", "TracesLike",
                    "__version__"}


def section(doc, name):
    return re.search(rf"^{name}\n-{{{len(name)}}}$", doc, re.M) is not None


def is_typeddict(obj):
    check = getattr(typing, "is_typeddict", None)  # Python >= 3.10
    return check(obj) if check else type(obj).__name__ == "_TypedDictMeta"


def public():
    out = [(f"slidercrank.{n}", getattr(sc, n)) for n in sc.__all__ if n not in NOT_DOCUMENTABLE]
    out += [(f"slidercrank.plot.{n}", getattr(plot, n)) for n in plot.__all__]
    out += [(f"slidercrank.fleet.{n}", getattr(fleet, n)) for n in fleet.__all__]
    return out


def methods():
    """(name, function, takes_arguments, returns_something) of the public classes' own
    public methods."""
    out = []
    for name, cls in public():
        if not inspect.isclass(cls) or is_typeddict(cls) or issubclass(cls, BaseException):
            continue
        for attr, raw in vars(cls).items():
            if attr.startswith("_") or isinstance(raw, property):
                continue
            func = getattr(cls, attr)
            if callable(func):
                out.append((f"{name}.{attr}", func))
    return out


def takes_arguments(func):
    return any(n not in ("self", "cls") for n in inspect.signature(func).parameters)


def returns_something(func):
    return typing.get_type_hints(func).get("return", None) is not type(None)


def test_the_aliases_are_not_functions_or_classes():
    for name in NOT_DOCUMENTABLE:
        obj = getattr(sc, name)
        assert not inspect.isroutine(obj) and not (inspect.isclass(obj) and obj.__doc__), name


@pytest.mark.parametrize("name, obj", public(), ids=[n for n, _ in public()])
def test_public_names_have_numpydoc_docstrings(name, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc and doc.splitlines()[0].strip(), f"{name} has no summary line"
    assert "_slidercrank.pyi" not in doc, f"{name} sends the reader to the stubs"
    assert section(doc, "Examples") and ">>> " in doc, f"{name} has no Examples"
    if inspect.isroutine(obj):
        if takes_arguments(obj):
            assert section(doc, "Parameters"), f"{name} has no Parameters"
        if returns_something(obj):
            assert section(doc, "Returns"), f"{name} has no Returns"
        for arg in inspect.signature(obj).parameters:
            bare = arg.lstrip("*")
            assert re.search(rf"^\*{{0,2}}{bare}\b", doc, re.M), f"{name}: `{arg}` undocumented"
    elif inspect.isclass(obj) and not is_typeddict(obj) and not issubclass(obj, BaseException):
        assert section(doc, "Parameters"), f"{name} has no Parameters (of its constructor)"


@pytest.mark.parametrize("name, func", methods(), ids=[n for n, _ in methods()])
def test_public_methods_have_numpydoc_docstrings(name, func):
    doc = inspect.getdoc(func) or ""
    assert doc, f"{name} has no docstring"
    if name.rsplit(".", 1)[1] in ("keys", "values", "items"):
        return  # the Mapping protocol's, documented by one line
    assert section(doc, "Examples") and ">>> " in doc, f"{name} has no Examples"
    if takes_arguments(func):
        assert section(doc, "Parameters"), f"{name} has no Parameters"
    if returns_something(func):
        assert section(doc, "Returns"), f"{name} has no Returns"


def test_properties_have_docstrings():
    for name, cls in public():
        if inspect.isclass(cls):
            for attr, raw in vars(cls).items():
                if isinstance(raw, property) and not attr.startswith("_"):
                    assert raw.__doc__, f"{name}.{attr}"


def test_help_shows_the_documentation():
    import pydoc

    text = pydoc.render_doc(sc.identify, renderer=pydoc.plaintext)
    assert "identify(traces" in text and "-> slidercrank._objects.IdentifyResult" in text
    assert "Parameters\n" in text and "intersample" in text and "Examples\n" in text
    text = pydoc.render_doc(sc.Trace, renderer=pydoc.plaintext)
    assert "to_csv" in text and "Crank speed, rad/s" in text
