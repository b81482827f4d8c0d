"""``Params`` and ``Trace``: small validated value objects over the plain dicts the compiled
core takes and returns. Both are read-only ``Mapping``s, so they can be passed anywhere a dict
is accepted (``simulate(params=...)``, ``identify(traces=...)``), and both pickle."""

import copy
import json
import os
from collections.abc import Mapping
from typing import Any, Dict, Iterator, Optional, Sequence, Union

import numpy as np

from slidercrank._slidercrank import check_params
from slidercrank._slidercrank import read_trace as _read_trace
from slidercrank._slidercrank import report_html

__all__ = ["Params", "Result", "Trace", "read_trace"]


class Params(Mapping):
    """Validated slider-crank parameters with the JSON keys of docs/formats.md#params-json (``mechanism``,
    ``motor``, ``load``, ``g``, optional ``effects``). Construction validates with the CLI's
    messages (ValueError naming the field); the object is immutable: ``to_dict()`` gives an
    editable copy.

    >>> from slidercrank import Params
    >>> p = Params.paper()
    >>> p["mechanism"]["r"]
    0.03
    >>> q = p.to_dict(); q["load"]["f_e"] = 0.5; Params(q)["load"]["f_e"]
    0.5
    """

    __slots__ = ("_data",)

    def __init__(self, data: Union[None, str, "os.PathLike[str]", Mapping[str, Any]] = None):
        if isinstance(data, Params):
            data = data._data
        plain = data if data is None or isinstance(data, (str, os.PathLike)) else dict(data)
        self._data: Dict[str, Any] = dict(check_params(plain))

    @classmethod
    def paper(cls) -> "Params":
        """The paper's Sec. 5.1 values."""
        return cls(None)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Params":
        """Validate a dict with the JSON keys."""
        return cls(dict(data))

    @classmethod
    def from_json(cls, text_or_path: Union[str, "os.PathLike[str]"]) -> "Params":
        """Validate a JSON string, or the JSON file at a path (an ``sc identify`` result or an
        ``sc diagnose`` report's ``extended.parameters`` works too)."""
        return cls(text_or_path)

    def to_dict(self) -> Dict[str, Any]:
        """An editable deep copy, every key present."""
        return copy.deepcopy(self._data)

    def to_json(self, indent: Optional[int] = None) -> str:
        """The JSON text (``sc simulate --params`` reads it)."""
        return json.dumps(self._data, indent=indent)

    def __getitem__(self, key: str) -> Any:
        return copy.deepcopy(self._data[key])

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Params):
            return self._data == other._data
        return NotImplemented

    def __hash__(self) -> int:
        return hash(json.dumps(self._data, sort_keys=True))

    def __repr__(self) -> str:
        return f"Params({self._data!r})"

    def __reduce__(self) -> Any:
        return (Params, (self._data,))


_CHANNELS = ("t", "theta", "omega", "alpha", "iq", "x_b", "v_b")


def _column(name: str, value: Any, n: Optional[int]) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"Trace.{name} must be an array of numbers: {e}") from None
    if a.ndim != 1:
        raise ValueError(f"Trace.{name} must be one-dimensional, not of shape {a.shape}")
    if n is not None and len(a) != n:
        raise ValueError(f"Trace.{name} has {len(a)} samples, t has {n}")
    a = a.view()
    a.flags.writeable = False
    return a


class Trace(Mapping):
    """A measured or simulated trace: numpy float64 arrays ``t`` (s), ``theta`` (rad), ``iq``
    (A) and optional ``omega`` (rad/s), ``alpha`` (rad/s^2), ``x_b`` (m), ``v_b`` (m/s), plus
    ``notes`` (what the reader did). Arrays of float64 are kept without a copy (as read-only
    views). A read-only ``Mapping`` of the present channels, so ``identify(trace)`` and
    ``diagnose(trace)`` take it as it is; it pickles. The finer checks (finite values,
    increasing t) are the core's, when the trace is used.

    >>> import slidercrank as sc
    >>> tr = sc.Trace.from_dict(sc.simulate(t_end=0.01))
    >>> len(tr), sorted(tr)[:3]
    (11, ['alpha', 'iq', 'omega'])
    """

    __slots__ = ("_columns", "notes")

    def __init__(
        self,
        t: Any,
        theta: Any,
        iq: Any,
        omega: Any = None,
        alpha: Any = None,
        x_b: Any = None,
        v_b: Any = None,
        notes: Sequence[str] = (),
    ):
        tt = _column("t", t, None)
        cols = {"t": tt}
        given = {"theta": theta, "iq": iq, "omega": omega, "alpha": alpha, "x_b": x_b, "v_b": v_b}
        for name in _CHANNELS[1:]:
            value = given[name]
            if value is None:
                if name in ("theta", "iq"):
                    raise ValueError(f"Trace.{name} is required")
                continue
            cols[name] = _column(name, value, len(tt))
        self._columns: Dict[str, np.ndarray] = {k: cols[k] for k in _CHANNELS if k in cols}
        self.notes = list(notes)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Trace":
        """From a dict of arrays (e.g. a :func:`slidercrank.simulate` result); other keys
        (``stats``) are ignored."""
        missing = [k for k in ("t", "theta", "iq") if k not in data]
        if missing:
            raise ValueError(f"a trace needs {', '.join(missing)}")
        return cls(**{k: data[k] for k in _CHANNELS if k in data}, notes=data.get("notes", ()))

    def __getattr__(self, name: str) -> Any:
        if name in _CHANNELS:
            return self._columns.get(name)
        raise AttributeError(name)

    def to_dict(self) -> Dict[str, np.ndarray]:
        """The present channels as writable copies."""
        return {k: v.copy() for k, v in self._columns.items()}

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` with one column per present channel (needs pandas)."""
        try:
            import pandas as pd  # type: ignore[import-untyped]
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Trace.to_pandas needs pandas: pip install pandas") from e
        return pd.DataFrame(self.to_dict())

    def __getitem__(self, key: str) -> np.ndarray:
        return self._columns[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns["t"])

    def __repr__(self) -> str:
        n = len(self)
        span = f"{self.t[0]:g}..{self.t[-1]:g} s" if n else "empty"
        return f"Trace({n} samples, {span}, channels {', '.join(self._columns)})"

    def __reduce__(self) -> Any:
        kw = dict(self._columns)
        return (_rebuild_trace, (kw, self.notes))


def _rebuild_trace(columns: Dict[str, np.ndarray], notes: Sequence[str]) -> Trace:
    return Trace(**columns, notes=notes)


def read_trace(path: Union[str, "os.PathLike[str]"], counts_per_rev: Optional[float] = None) -> Trace:
    """Read a trace CSV as ``sc identify`` and ``sc diagnose`` do (comments, index columns,
    wrapped angles, raw counts with ``counts_per_rev``); errors name the file, line and column.
    """
    d = _read_trace(path, counts_per_rev)
    notes = d.pop("notes")
    return Trace(**d, notes=notes)


class Result(dict):  # type: ignore[type-arg]
    """What :func:`slidercrank.identify` and :func:`slidercrank.diagnose` return: the JSON
    object the CLI writes, as a dict with the same keys, plus ``to_dict()`` (a plain deep
    copy) and ``parameters`` (the identified, or for a diagnosis the extended, parameters as
    :class:`Params`). It pickles like a dict."""

    def to_dict(self) -> Dict[str, Any]:
        """A plain, deep copy."""
        return copy.deepcopy(dict(self))

    @property
    def parameters(self) -> Params:
        """The full parameter object: ``parameters`` of an identification, or
        ``extended.parameters`` of a diagnosis."""
        if "parameters" in self:
            return Params(self["parameters"])
        return Params(self["extended"]["parameters"])

    def _repr_html_(self) -> str:
        """The one-page HTML report (:func:`slidercrank.report_html`), shown by Jupyter."""
        return report_html(self)
