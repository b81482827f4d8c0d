"""The value objects of :mod:`slidercrank`, over the plain dicts the compiled core takes and
returns:

- :class:`Params`: validated parameters, a read-only mapping with the JSON keys;
- :class:`Trace`: a trace's channels (numpy float64 arrays), what :func:`slidercrank.simulate`
  and :func:`read_trace` return and what identify, diagnose, fleet and plot take;
- :class:`IdentifyResult`, :class:`DiagnoseReport` and :class:`AxisDiagnoseReport` (each a
  :class:`Result`, a ``dict``): what :func:`slidercrank.identify`, :func:`slidercrank.diagnose`
  and :func:`slidercrank.diagnose_axis` return, the CLI's JSON object with typed attributes.

All are mappings, so each goes wherever a dict of the same keys went, and all pickle.
"""

import copy
import json
import os
from collections.abc import Mapping
from typing import (
    IO,
    Any,
    ClassVar,
    Dict,
    FrozenSet,
    ItemsView,
    Iterator,
    KeysView,
    List,
    Optional,
    Sequence,
    Type,
    TypeVar,
    Union,
    ValuesView,
)

import numpy as np

from slidercrank import _slidercrank
from slidercrank._slidercrank import check_params
from slidercrank._slidercrank import read_trace as _read_trace
from slidercrank._types import (
    AxisDiagnoseReportDict,
    AxisIdentifyResultDict,
    DiagnoseReportDict,
    FloatArray,
    Generation,
    IdentifyInput,
    IdentifyResultDict,
    IdentifyRms,
    SimulationStats,
)

__all__ = [
    "AxisDiagnoseReport",
    "DiagnoseReport",
    "IdentifyResult",
    "Params",
    "Result",
    "Trace",
    "read_trace",
]

PathType = Union[str, "os.PathLike[str]"]


def _json_text_or_path(text_or_path: Union[str, "os.PathLike[str]"]) -> str:
    """JSON text as given, or read from the file it names: a str is JSON text when it starts
    with ``{`` or ``[`` (after whitespace and a byte-order mark), as for ``params=``."""
    if isinstance(text_or_path, str) and text_or_path.lstrip("\ufeff \t\r\n").startswith(("{", "[")):
        return text_or_path
    with open(text_or_path, encoding="utf-8-sig") as f:
        return f.read()


class Params(Mapping[str, Any]):
    """Validated slider-crank parameters: a read-only mapping with the JSON keys.

    The keys are those of docs/formats.md#params-json: ``kind``, ``mechanism`` (``m1``, ``m2``,
    ``m3`` in kg; ``r``, ``l`` in m), ``motor`` (``kt`` N m/A, ``jm`` kg m^2, ``bm``
    N m s/rad), ``load`` (``f_b``, ``f_e`` in N), ``g`` (m/s^2) and, when effects are
    present, ``effects`` (``{identifier: {key: value}}``, see :func:`slidercrank.effects`),
    and, when not zero, ``theta_offset`` (rad: the crank-angle encoder's reading minus the
    mechanical angle). Construction validates with the CLI's messages. The object is
    immutable and hashable; indexing hands out copies, and :meth:`to_dict` gives an editable
    copy. A ``Params`` goes wherever a params dict goes (``simulate(params=...)``,
    ``identify(..., params=...)``).

    Parameters
    ----------
    data : None, str, os.PathLike or Mapping, optional
        None for the paper's Sec. 5.1 values; a mapping with the JSON keys (a dict, another
        ``Params``, an identification's ``parameters``); an :class:`IdentifyResult` or a
        :class:`DiagnoseReport` (its :attr:`Result.parameters`); a JSON string; or the path of
        a JSON file (an ``sc identify`` result file works too). A ``str`` that does not start
        with ``{`` is read as a path.

    Raises
    ------
    ValueError
        Invalid parameters; the message names the field (``invalid parameter `mechanism.l` =
        0.01: must be greater than r``), or malformed JSON.
    TypeError
        ``data`` of another type.
    FileNotFoundError
        A path that does not exist.

    See Also
    --------
    slidercrank.paper_params : the paper's values as a plain dict.
    slidercrank.check_params : validate without building an object.

    Examples
    --------
    >>> import slidercrank as sc
    >>> p = sc.Params.paper()
    >>> p["mechanism"]["r"]
    0.03
    >>> q = p.to_dict()
    >>> q["load"]["f_e"] = 0.5
    >>> sc.Params(q)["load"]["f_e"]
    0.5
    >>> sc.Params.from_json(p.to_json()) == p
    True
    """

    __slots__ = ("_data",)

    def __init__(self, data: Union[None, PathType, Mapping[str, Any]] = None):
        if isinstance(data, Result):
            data = data.parameters
        if isinstance(data, Params):
            data = data._data
        plain = data if data is None or isinstance(data, (str, os.PathLike)) else dict(data)
        self._data: Dict[str, Any] = dict(check_params(plain))

    @classmethod
    def paper(cls) -> "Params":
        """The paper's Sec. 5.1 parameters.

        Returns
        -------
        Params
            m1 = 0.232, m2 = 0.332, m3 = 0.600 kg; r = 0.030, l = 0.217 m; Kt = 0.5652 N m/A,
            Jm = 6.7e-5 kg m^2, Bm = 1.43e-2 N m s/rad; f_b = 0.100, f_e = 0 N; g = 9.81 m/s^2.

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.Params.paper()["motor"]["kt"]
        0.5652
        """
        return cls(None)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Params":
        """Validate a mapping with the JSON keys.

        Parameters
        ----------
        data : Mapping
            The parameter object (nested dicts with the keys of docs/formats.md#params-json).

        Returns
        -------
        Params
            The validated parameters.

        Raises
        ------
        ValueError
            Invalid parameters, naming the field.

        Examples
        --------
        >>> import slidercrank as sc
        >>> d = sc.paper_params()
        >>> d["mechanism"]["m3"] = 1.0
        >>> sc.Params.from_dict(d)["mechanism"]["m3"]
        1.0
        """
        return cls(dict(data))

    @classmethod
    def from_json(cls, text_or_path: PathType) -> "Params":
        """Validate JSON text, or the JSON file at a path.

        Parameters
        ----------
        text_or_path : str or os.PathLike
            JSON text (a ``str`` starting with ``{``), or the path of a JSON file: a params
            file, an ``sc identify`` result, or an ``sc diagnose`` report's
            ``extended.parameters`` written out.

        Returns
        -------
        Params
            The validated parameters.

        Raises
        ------
        ValueError
            Malformed JSON or invalid parameters (the message names the field).
        FileNotFoundError
            A path that does not exist.

        Examples
        --------
        >>> import slidercrank as sc
        >>> p = sc.Params.paper()
        >>> sc.Params.from_json(p.to_json()) == p
        True
        """
        return cls(text_or_path)

    def to_dict(self) -> Dict[str, Any]:
        """An editable deep copy with every key.

        Returns
        -------
        dict
            The parameter object, as :func:`slidercrank.paper_params` returns it.

        Examples
        --------
        >>> import slidercrank as sc
        >>> d = sc.Params.paper().to_dict()
        >>> d["g"] = 1.62                      # the Moon; the Params is unchanged
        >>> sc.Params(d)["g"]
        1.62
        """
        return copy.deepcopy(self._data)

    def to_json(self, indent: Optional[int] = None) -> str:
        """The JSON text, which ``sc simulate --params`` and :meth:`from_json` read.

        Parameters
        ----------
        indent : int, optional
            Indentation of the JSON text; None writes one line.

        Returns
        -------
        str
            The JSON object.

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.Params.paper().to_json()[:40]
        '{"kind": "slider_crank", "mechanism": {"'
        """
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


def _column(name: str, value: Any, n: Optional[int], own: bool) -> FloatArray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"Trace.{name} must be an array of numbers: {e}") from None
    if a.ndim != 1:
        raise ValueError(f"Trace.{name} must be one-dimensional, not of shape {a.shape}")
    if n is not None and len(a) != n:
        raise ValueError(f"Trace.{name} has {len(a)} samples, t has {n}")
    if not own:
        a = a.view()
        a.flags.writeable = False
    return a


class Trace(Mapping[str, Any]):
    """A measured or simulated trace: numpy float64 channels, with statistics and notes.

    The channels are ``t`` (s), ``theta`` (rad), ``iq`` (A) and the optional ``omega``
    (rad/s), ``alpha`` (rad/s^2), ``x_b`` (m) and ``v_b`` (m/s), as attributes (None when
    absent) and as keys. :func:`slidercrank.simulate` and :func:`read_trace` return a
    ``Trace``; :func:`slidercrank.identify`, :func:`slidercrank.diagnose` (also
    ``validate=``), :func:`slidercrank.fleet.identify_many` and the :mod:`slidercrank.plot`
    helpers take one wherever they take a path or a dict of arrays, and
    ``simulate(input=trace)`` replays its ``iq`` as ``input="csv:FILE"`` replays its CSV.

    A ``Trace`` is a mapping with the keys of the dict that ``simulate`` used to return: the
    present channels in the CSV's column order, then ``stats`` when it has statistics. As for
    a pandas DataFrame, ``len()`` is the number of samples and iteration gives the keys.
    Arrays given to the constructor are kept without a copy, as read-only views (writing
    through the trace cannot change your data); the arrays of a ``simulate`` or ``read_trace``
    result belong to it alone and are writable. Two traces are equal when they have the same
    channels with the same values (``stats`` and ``notes`` are not compared), so
    ``read_trace(path)`` equals the trace that ``to_csv(path)`` wrote. It pickles.

    Parameters
    ----------
    t : array_like
        Sample times, s (strictly increasing, for identify and diagnose).
    theta : array_like
        Crank angle, rad, one value per sample.
    iq : array_like
        q-axis current, A.
    omega : array_like, optional
        Crank speed, rad/s.
    alpha : array_like, optional
        Crank acceleration, rad/s^2.
    x_b : array_like, optional
        Slider position, m.
    v_b : array_like, optional
        Slider velocity, m/s.
    notes : sequence of str, optional
        What made or read the trace (:func:`read_trace` fills it in). Identify and diagnose
        report them as they report the reader's notes of a trace file.
    stats : dict, optional
        The integrator's statistics (:class:`slidercrank.SimulationStats`; ``simulate`` fills
        it in).

    Raises
    ------
    ValueError
        ``theta`` or ``iq`` missing, a channel not one-dimensional, or of another length than
        ``t``. (The finer checks, finite values and increasing ``t``, are the core's, when the
        trace is used.)
    TypeError
        A channel that is not numbers.

    See Also
    --------
    read_trace : read a trace CSV.
    slidercrank.simulate : a simulated trace.

    Examples
    --------
    >>> import slidercrank as sc
    >>> tr = sc.simulate(t_end=0.01)
    >>> tr
    Trace(11 samples, 0..0.01 s, channels t, theta, omega, alpha, iq, x_b, v_b; stats)
    >>> len(tr), list(tr)[:3], tr.stats["steps"]
    (11, ['t', 'theta', 'omega'], 10)
    >>> own = sc.Trace(t=[0.0, 0.1, 0.2], theta=[0.0, 0.01, 0.04], iq=[0.4, 0.4, 0.4])
    >>> own.omega is None, float(own["theta"][-1])
    (True, 0.04)
    """

    __slots__ = ("_columns", "notes", "stats")

    #: The channel names, in the column order of the trace CSV.
    CHANNELS: ClassVar[Sequence[str]] = _CHANNELS

    _columns: Dict[str, FloatArray]
    notes: List[str]
    """What made or read the trace (e.g. the reader's notes on skipped lines)."""
    stats: Optional[SimulationStats]
    """The integrator's statistics of a :func:`slidercrank.simulate` result, else None."""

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
        stats: Optional[Mapping[str, Any]] = None,
    ):
        given = {"t": t, "theta": theta, "omega": omega, "alpha": alpha, "iq": iq}
        given.update(x_b=x_b, v_b=v_b)
        self._fill(given, notes, stats, own=False)

    def _fill(
        self,
        given: Mapping[str, Any],
        notes: Sequence[str],
        stats: Optional[Mapping[str, Any]],
        own: bool,
    ) -> None:
        tt = _column("t", given.get("t"), None, own)
        cols = {"t": tt}
        for name in _CHANNELS[1:]:
            value = given.get(name)
            if value is None:
                if name in ("theta", "iq"):
                    raise ValueError(f"Trace.{name} is required")
                continue
            cols[name] = _column(name, value, len(tt), own)
        self._columns = cols
        self.notes = list(notes)
        self.stats = None if stats is None else dict(stats)  # type: ignore[assignment]

    @classmethod
    def _adopt(
        cls,
        columns: Mapping[str, Any],
        notes: Sequence[str] = (),
        stats: Optional[Mapping[str, Any]] = None,
    ) -> "Trace":
        """A trace that owns ``columns`` (fresh arrays nobody else holds): kept writable."""
        tr = cls.__new__(cls)
        tr._fill(columns, notes, stats, own=True)
        return tr

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Trace":
        """A trace from a mapping of arrays.

        Parameters
        ----------
        data : Mapping
            ``t``, ``theta``, ``iq`` and any of ``omega``, ``alpha``, ``x_b``, ``v_b`` (arrays
            or sequences of numbers); ``stats`` and ``notes`` are kept when present, other keys
            are ignored. A plain simulate dict, another ``Trace`` or :meth:`to_dict`'s output.

        Returns
        -------
        Trace
            A trace whose float64 arrays are read-only views of those given (no copy).

        Raises
        ------
        ValueError
            ``t``, ``theta`` or ``iq`` missing, or channels of different lengths.

        Examples
        --------
        >>> import numpy as np, slidercrank as sc
        >>> d = {"t": np.arange(3) * 0.1, "theta": np.zeros(3), "iq": np.ones(3), "x": 1}
        >>> sc.Trace.from_dict(d)
        Trace(3 samples, 0..0.2 s, channels t, theta, iq)
        """
        missing = [k for k in ("t", "theta", "iq") if k not in data]
        if missing:
            raise ValueError(f"a trace needs {', '.join(missing)}")
        if isinstance(data, Trace):
            notes: Sequence[str] = data.notes
            stats: Optional[Mapping[str, Any]] = data.stats
        else:
            notes, stats = data.get("notes", ()), data.get("stats")
        columns = {k: data[k] for k in _CHANNELS if k in data}
        return cls(**columns, notes=notes, stats=stats)

    # -- the channels ---------------------------------------------------------------------

    @property
    def t(self) -> FloatArray:
        """Sample times, s."""
        return self._columns["t"]

    @property
    def theta(self) -> FloatArray:
        """Crank angle, rad (unwrapped)."""
        return self._columns["theta"]

    @property
    def iq(self) -> FloatArray:
        """q-axis current, A (for a simulation, the value that applies from ``t`` on)."""
        return self._columns["iq"]

    @property
    def omega(self) -> Optional[FloatArray]:
        """Crank speed, rad/s, or None when not measured."""
        return self._columns.get("omega")

    @property
    def alpha(self) -> Optional[FloatArray]:
        """Crank acceleration, rad/s^2, or None when not measured."""
        return self._columns.get("alpha")

    @property
    def x_b(self) -> Optional[FloatArray]:
        """Slider position, m, or None when not measured."""
        return self._columns.get("x_b")

    @property
    def v_b(self) -> Optional[FloatArray]:
        """Slider velocity, m/s, or None when not measured."""
        return self._columns.get("v_b")

    @property
    def channels(self) -> List[str]:
        """The present channels' names, in the CSV's column order."""
        return list(self._columns)

    # -- conversions ----------------------------------------------------------------------

    def to_dict(self) -> Dict[str, Any]:
        """The mapping as a plain dict of writable copies.

        Returns
        -------
        dict
            The present channels (new float64 arrays) and, when present, ``stats`` (a copy):
            the dict that ``simulate`` used to return.

        Examples
        --------
        >>> import slidercrank as sc
        >>> d = sc.simulate(t_end=0.01).to_dict()
        >>> d["theta"][:] = 0.0                # a copy: edit it freely
        >>> sorted(d)[:3], type(d["stats"])
        (['alpha', 'iq', 'omega'], <class 'dict'>)
        """
        out: Dict[str, Any] = {k: v.copy() for k, v in self._columns.items()}
        if self.stats is not None:
            out["stats"] = copy.deepcopy(self.stats)
        return out

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` with one column per present channel (needs pandas).

        Returns
        -------
        pandas.DataFrame
            Columns ``t``, ``theta``, ... in the CSV's order, one row per sample (copies).

        Raises
        ------
        ImportError
            pandas is not installed.

        Examples
        --------
        >>> import slidercrank as sc
        >>> df = sc.simulate(t_end=0.01, drop=["slider"]).to_pandas()
        >>> df.shape, list(df.columns)
        ((11, 5), ['t', 'theta', 'omega', 'alpha', 'iq'])
        """
        try:
            import pandas as pd  # type: ignore[import-untyped]
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Trace.to_pandas needs pandas: pip install pandas") from e
        return pd.DataFrame({k: v.copy() for k, v in self._columns.items()})

    def to_csv(self, path: Union[None, PathType, IO[str]] = None) -> Optional[str]:
        """Write the trace CSV that :func:`read_trace` and ``sc identify`` read.

        The header names the present channels in the column order of ``sc simulate --out``;
        every number is written in the shortest form that reads back to the same float64,
        so ``read_trace(path) == trace`` (a trace needs 10 samples to be read back, and a
        theta that looks wrapped within one turn is unwrapped by the reader).

        Parameters
        ----------
        path : str, os.PathLike, text file or None, optional
            Where to write: a file path (overwritten), an open text file, or None to return
            the text.

        Returns
        -------
        str or None
            The CSV text when ``path`` is None, else None.

        Raises
        ------
        OSError
            The file cannot be written.

        Examples
        --------
        >>> import os, tempfile, slidercrank as sc
        >>> tr = sc.simulate(t_end=0.05)
        >>> print(tr.to_csv().splitlines()[0])
        t,theta,omega,alpha,iq,x_b,v_b
        >>> path = os.path.join(tempfile.mkdtemp(), "run.csv")
        >>> tr.to_csv(path)
        >>> sc.read_trace(path) == tr
        True
        """
        names = list(self._columns)
        rows = zip(*(self._columns[k].tolist() for k in names))
        lines = [",".join(names)]
        lines.extend(",".join(map(repr, row)) for row in rows)
        text = "\n".join(lines) + "\n"
        if path is None:
            return text
        if hasattr(path, "write"):
            path.write(text)
            return None
        with open(path, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        return None

    # -- the mapping ----------------------------------------------------------------------

    def _plain(self) -> Dict[str, Any]:
        out: Dict[str, Any] = dict(self._columns)
        if self.stats is not None:
            out["stats"] = self.stats
        return out

    def __getitem__(self, key: str) -> Any:
        if key == "stats" and self.stats is not None:
            return self.stats
        return self._columns[key]

    def __iter__(self) -> Iterator[str]:
        yield from self._columns
        if self.stats is not None:
            yield "stats"

    def __contains__(self, key: object) -> bool:
        return key in self._columns or (key == "stats" and self.stats is not None)

    def __len__(self) -> int:
        return len(self._columns["t"])

    def keys(self) -> KeysView[str]:
        """The keys: the present channels, then ``stats`` if present (as a dict's keys)."""
        return self._plain().keys()

    def values(self) -> ValuesView[Any]:
        """The channels' arrays, then the stats dict if present."""
        return self._plain().values()

    def items(self) -> ItemsView[str, Any]:
        """(key, value) pairs, as :meth:`keys` orders them."""
        return self._plain().items()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Trace):
            return NotImplemented
        a, b = self._columns, other._columns
        return list(a) == list(b) and all(np.array_equal(a[k], b[k]) for k in a)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        n = len(self)
        span = f"{self.t[0]:g}..{self.t[-1]:g} s" if n else "empty"
        extra = "; stats" if self.stats is not None else ""
        return f"Trace({n} samples, {span}, channels {', '.join(self._columns)}{extra})"

    def __reduce__(self) -> Any:
        return (_rebuild_trace, (dict(self._columns), self.notes, self.stats))


def _rebuild_trace(
    columns: Dict[str, Any], notes: Sequence[str], stats: Optional[Mapping[str, Any]] = None
) -> Trace:
    # The unpickled arrays belong to the new trace alone.
    return Trace._adopt(columns, notes, stats)


def read_trace(
    path: PathType, counts_per_rev: Optional[float] = None, time_scale: float = 1.0
) -> Trace:
    """Read a trace CSV as ``sc identify`` and ``sc diagnose`` do.

    The format of docs/formats.md#trace-csv: a header naming ``t``, ``theta``, ``iq`` and any
    of ``omega``, ``alpha``, ``x_b``, ``v_b`` (any order; other columns such as an index are
    ignored), ``#`` comments and blank lines skipped, wrapped angles unwrapped, and at least 10
    rows. What the reader did is in the result's ``notes``.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.
    counts_per_rev : float, optional
        ``theta`` holds raw encoder counts, this many per revolution (converted to rad).
    time_scale : float, default 1.0
        Seconds per unit of the file's ``t`` column: ``1e-3`` if ``t`` is in milliseconds,
        ``1e-6`` in microseconds (``t`` is multiplied by it; a note says so). The error on a
        ``t`` that looks like milliseconds or microseconds suggests the value.

    Returns
    -------
    Trace
        The present channels (writable float64 arrays) and the reader's ``notes``.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        A malformed file; the message names the file, line and column (``bad.csv line 3,
        column 2 (`theta`): `abc` is not a number``).

    See Also
    --------
    Trace.to_csv : write one.

    Examples
    --------
    >>> import os, tempfile, slidercrank as sc
    >>> path = os.path.join(tempfile.mkdtemp(), "run.csv")
    >>> sc.simulate(t_end=0.05, drop=["alpha", "slider"]).to_csv(path)
    >>> tr = sc.read_trace(path)
    >>> tr, tr.notes
    (Trace(51 samples, 0..0.05 s, channels t, theta, omega, iq), [])
    """
    d = _read_trace(path, counts_per_rev, time_scale)
    notes = d.pop("notes")
    return Trace._adopt(d, notes)


# -- results ------------------------------------------------------------------------------

R = TypeVar("R", bound="Result")


def _short(value: Any) -> str:
    """A compact repr: floats to 6 significant digits, long lists by their length."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k!r}: {_short(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list) and len(repr(value)) > 80:
        return f"[{len(value)} items]"
    return repr(value)


class Result(Dict[str, Any]):
    """The base of :class:`IdentifyResult`, :class:`DiagnoseReport`,
    :class:`AxisDiagnoseReport` and :class:`AxisIdentifyResult`: the JSON object the CLI
    writes, as a ``dict`` with the same keys and values, plus conversions.

    A ``Result`` is a ``dict`` (every dict operation, ``json.dumps`` and pickling work as
    before), with :meth:`to_dict`, :meth:`to_json`, :meth:`from_json`, :attr:`parameters` and
    a short ``repr`` (print ``r.to_dict()`` for everything). In Jupyter it renders as the
    page of :func:`slidercrank.report_html`. A result made by :func:`slidercrank.identify`,
    :func:`slidercrank.diagnose` or :func:`slidercrank.diagnose_axis` keeps the curves of its
    run (which the JSON does not hold) for the page's figures, in this process: a copy keeps
    them, while a result read back with :meth:`from_json`, unpickled or built from a dict has
    the figures its JSON allows.

    Parameters
    ----------
    data : Mapping, optional
        The JSON object (as the compiled core or ``json.load`` gives it).

    Examples
    --------
    >>> import slidercrank as sc
    >>> fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
    >>> isinstance(fit, sc.Result) and isinstance(fit, dict)
    True
    """

    #: Keys shown by ``repr`` (subclasses choose theirs).
    _SHOWN: ClassVar[Sequence[str]] = ()

    #: The curves behind the page's figures (the compiled core's opaque ``Figures``), kept by
    #: the function that made the result in this process; None for a result read back from
    #: JSON, unpickled or built from a dict (its page then has the figures the JSON allows).
    _figures: Any = None

    @classmethod
    def _with_figures(cls: Type[R], data: Mapping[str, Any], figures: Any) -> R:
        """A result of ``data`` that keeps ``figures`` for its page."""
        result = cls(data)
        result._figures = figures
        return result

    def to_dict(self) -> Dict[str, Any]:
        """A plain, deep copy.

        Returns
        -------
        dict
            The JSON object as plain dicts and lists.

        Examples
        --------
        >>> import slidercrank as sc
        >>> fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
        >>> type(fit.to_dict()) is dict and fit.to_dict() == fit
        True
        """
        return copy.deepcopy(dict(self))

    def to_json(self, indent: Optional[int] = None) -> str:
        """The JSON text (the keys and values of the CLI's ``--out`` file).

        Parameters
        ----------
        indent : int, optional
            Indentation; None writes one line.

        Returns
        -------
        str
            The JSON object, which :meth:`from_json` reads back to an equal result.

        Examples
        --------
        >>> import slidercrank as sc
        >>> fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
        >>> sc.IdentifyResult.from_json(fit.to_json()) == fit
        True
        """
        return json.dumps(self, indent=indent)

    @classmethod
    def from_json(cls: Type[R], text_or_path: PathType) -> R:
        """Read a result from JSON text or a JSON file (e.g. ``sc identify --out fit.json``).

        Parameters
        ----------
        text_or_path : str or os.PathLike
            JSON text (a ``str`` starting with ``{``), or the path of a JSON file.

        Returns
        -------
        Result
            An object of the class it is called on, with the file's keys.

        Raises
        ------
        ValueError
            Malformed JSON, or JSON that is not an object.
        FileNotFoundError
            A path that does not exist.

        Examples
        --------
        >>> import slidercrank as sc
        >>> sc.IdentifyResult.from_json('{"method": "rls", "estimate": {"m3": 0.6}}').estimate
        {'m3': 0.6}
        """
        data = json.loads(_json_text_or_path(text_or_path))
        if not isinstance(data, dict):
            raise ValueError(f"{cls.__name__}.from_json: the JSON is not an object")
        return cls(data)

    @property
    def parameters(self) -> Params:
        """The full parameter object as :class:`Params`: an identification's ``parameters``
        (the estimates written in), or a diagnosis's ``extended.parameters`` (the extended
        model). ``r["parameters"]`` is the same as a plain dict."""
        if "parameters" in self:
            return Params(self["parameters"])
        return Params(self["extended"]["parameters"])

    def _repr_html_(self) -> Optional[str]:
        """HTML for Jupyter: the page of :func:`slidercrank.report_html`, when the compiled
        core has its renderer."""
        render = getattr(_slidercrank, "report_html", None)
        return None if render is None else render(self, self._figures)

    # The curves of the figures stay in this process: a copy shares them (they are immutable),
    # a pickle carries the JSON object alone (as a fleet's results come back from Dask).
    def __copy__(self: R) -> R:
        return type(self)._with_figures(self, self._figures)

    def __deepcopy__(self: R, memo: Dict[int, Any]) -> R:
        return type(self)._with_figures(copy.deepcopy(dict(self), memo), self._figures)

    def __reduce__(self) -> Any:
        return (type(self), (dict(self),))

    def __repr__(self) -> str:
        shown = [k for k in self._SHOWN if k in self]
        parts = [f"{k}={_short(self[k])}" for k in shown]
        rest = len(self) - len(shown)
        if rest:
            parts.append(f"... {rest} more key{'s' if rest != 1 else ''}")
        return f"{type(self).__name__}({', '.join(parts)})"


class IdentifyResult(Result):
    """The result of :func:`slidercrank.identify`: the JSON object that ``sc identify`` writes
    (docs/formats.md#identify-result-json), as a ``dict`` with typed attributes.

    ``fit["estimate"]`` and ``fit.estimate`` are the same dict. ``fit.parameters`` is the full
    parameter object with the estimates written in, as :class:`Params`, usable as
    ``params=``; ``fit["parameters"]`` is the same as a plain dict. Non-finite numbers are None,
    as in the JSON file.

    Parameters
    ----------
    data : Mapping, optional
        The JSON object (as the compiled core or ``json.load`` gives it).

    See Also
    --------
    slidercrank.identify : makes one.

    Examples
    --------
    >>> import slidercrank as sc
    >>> fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
    >>> fit.method, sorted(fit.estimate), round(fit.estimate["m3"], 6)
    ('rls', ['m1', 'm2', 'm3'], 0.6)
    >>> fit.parameters["mechanism"]["m3"] == fit["parameters"]["mechanism"]["m3"]
    True
    """

    #: The keys every identification has (as ``typing.TypedDict`` names them).
    __required_keys__: ClassVar[FrozenSet[str]] = IdentifyResultDict.__required_keys__
    #: The keys present only when their stage ran (``refine``, ``slider``, ...).
    __optional_keys__: ClassVar[FrozenSet[str]] = IdentifyResultDict.__optional_keys__

    _SHOWN = ("method", "estimate", "stderr", "rms", "warnings")

    @property
    def method(self) -> str:
        """``rga``, ``rga-paper``, ``rls`` or ``varpro`` (``+refine`` when refined)."""
        return self["method"]  # type: ignore[no-any-return]

    @property
    def estimate(self) -> Dict[str, float]:
        """The free parameters' estimates by name (m1, m2, m3 in kg; r, l in m; c_d in
        N m s/rad)."""
        return self["estimate"]  # type: ignore[no-any-return]

    @property
    def stderr(self) -> Dict[str, float]:
        """Their standard errors, in the same units (docs/formats.md#identify-result-json)."""
        return self["stderr"]  # type: ignore[no-any-return]

    @property
    def correlation(self) -> Dict[str, Dict[str, float]]:
        """Their correlations, by name pair."""
        return self["correlation"]  # type: ignore[no-any-return]

    @property
    def condition_number(self) -> Optional[float]:
        """Condition number of the relatively scaled problem (None where infinite)."""
        return self.get("condition_number")

    @property
    def identifiability(self) -> Dict[str, Any]:
        """Which estimates the data determine: ``verdict`` by name (``identified`` or
        ``not_identifiable``) and, when some are not, the ``free_direction`` the data leave
        free with its relative standard error."""
        return self["identifiability"]  # type: ignore[no-any-return]

    @property
    def fitness(self) -> Optional[float]:
        """D / sum E_i^2 (Eq. 37a); None where infinite (an exact fit)."""
        return self.get("fitness")

    @property
    def rms(self) -> IdentifyRms:
        """RMS errors: ``equation`` (N m), and ``theta`` (rad), ``omega`` (rad/s) of
        re-simulating every trace."""
        return self["rms"]  # type: ignore[no-any-return]

    @property
    def history(self) -> Union[List[Generation], List[List[float]], None]:
        """GA: one record per generation; RLS: the estimate after each sample; else None."""
        return self.get("history")

    @property
    def history_genes(self) -> List[str]:
        """The genes of the GA history, in order (RLS: the estimated parameters)."""
        return self["history_genes"]  # type: ignore[no-any-return]

    @property
    def seed(self) -> Optional[int]:
        """The GA seed (None for rls and varpro)."""
        return self.get("seed")

    @property
    def elapsed_s(self) -> float:
        """Wall time of the identification, s."""
        return self["elapsed_s"]  # type: ignore[no-any-return]

    @property
    def evaluations(self) -> int:
        """Equation-error passes over the samples."""
        return self["evaluations"]  # type: ignore[no-any-return]

    @property
    def inputs(self) -> List[IdentifyInput]:
        """Per trace: ``file`` (the path, or ``trace`` / ``traces[i]``), ``samples``,
        ``notes``."""
        return self["inputs"]  # type: ignore[no-any-return]

    @property
    def warnings(self) -> List[str]:
        """E.g. an estimate at its search bound, a poorly determined combination."""
        return self["warnings"]  # type: ignore[no-any-return]

    @property
    def refine(self) -> Optional[Dict[str, float]]:
        """Output-error refinement ``{cost_before, cost_after}``; None without ``refine``."""
        return self.get("refine")

    @property
    def slider(self) -> Optional[Dict[str, Any]]:
        """What the slider measurements added; None when none were used."""
        return self.get("slider")

    @property
    def intersample(self) -> Optional[Dict[str, Any]]:
        """The reading of the current between samples: ``choice``, ``used``,
        ``equation_sse``."""
        return self.get("intersample")

    @property
    def derivative_sensitivity(self) -> Optional[Dict[str, Any]]:
        """How the estimates move with a longer differentiation window, or None."""
        return self.get("derivative_sensitivity")

    @property
    def replica_check(self) -> Optional[Dict[str, Any]]:
        """The replica check of the equation-error estimate, or None: ``replicas``, and by
        name ``shift`` (the estimator's bias at the estimate), ``spread`` and ``uncorrected``
        (the estimate before the bias correction; ``estimate`` is it minus ``shift``)."""
        return self.get("replica_check")


class DiagnoseReport(Result):
    """The result of :func:`slidercrank.diagnose`: the report that ``sc diagnose`` writes
    (docs/formats.md#diagnosis-report-json), as a ``dict`` with typed attributes.

    ``report["verdict"]`` and ``report.verdict`` are the same. ``report.parameters`` is the
    extended model's full parameter object as :class:`Params` (``extended.parameters``),
    usable as ``params=``; :attr:`effects` lists the effects found. Nested objects are plain
    dicts and lists with the documented keys; every non-finite number is None.

    Parameters
    ----------
    data : Mapping, optional
        The JSON object (as the compiled core or ``json.load`` gives it).

    See Also
    --------
    slidercrank.diagnose : makes one.

    Examples
    --------
    >>> import slidercrank as sc
    >>> truth = {"crank_viscous_damping": {"c_d": 3e-4}}
    >>> run = sc.simulate(effects=truth, t_end=2, dt=0.02, noise_omega=0.01, seed=1)
    >>> r = sc.diagnose(run, effects=["crank_viscous_damping", "torque_ripple"], refine=False)
    >>> r.verdict, r.effects
    ('effects_found', ['crank_viscous_damping'])
    >>> sc.simulate(r.parameters, t_end=0.1).stats["steps"]   # the extended model runs
    100
    """

    #: The keys of every report (as ``typing.TypedDict`` names them).
    __required_keys__: ClassVar[FrozenSet[str]] = DiagnoseReportDict.__required_keys__
    __optional_keys__: ClassVar[FrozenSet[str]] = DiagnoseReportDict.__optional_keys__

    @property
    def verdict(self) -> str:
        """``effects_found``, ``no_significant_effect`` or ``unexplained_residual``."""
        return self["verdict"]  # type: ignore[no-any-return]

    @property
    def effects(self) -> List[str]:
        """The identifiers of the effects found, in the order selected."""
        return [f["effect"] for f in self.get("findings", [])]

    @property
    def findings(self) -> List[Dict[str, Any]]:
        """One per selected effect: ``effect``, ``parameters``, ``stderr``, ``gain``,
        ``confounded_with``, ``ranked_by``, ``separation``, ``rivals``."""
        return self["findings"]  # type: ignore[no-any-return]

    @property
    def partial_findings(self) -> List[Dict[str, Any]]:
        """With the verdict ``unexplained_residual``: the effects (shaped like ``findings``) the
        selection added. Each improves the fit, but with a structured residual left each may
        be the catalogue's nearest match to something outside it, so none is named as a cause
        (``findings`` is then empty). Empty with any other verdict."""
        return self.get("partial_findings", [])  # type: ignore[no-any-return]

    @property
    def mechanism(self) -> str:
        """Always ``slider_crank`` (an axis report's is ``axis``: both share this schema)."""
        return self["mechanism"]  # type: ignore[no-any-return]

    @property
    def free(self) -> List[str]:
        """The baseline's free parameters (``m1``, ``m2``, ``m3`` by default)."""
        return self["free"]  # type: ignore[no-any-return]

    @property
    def residual(self) -> Dict[str, Any]:
        """What the extended model leaves: ``extended["residual_tests"]`` again, at the top
        level as in the axis report."""
        return self["residual"]  # type: ignore[no-any-return]

    @property
    def baseline(self) -> Dict[str, Any]:
        """The baseline model: ``parameters``, ``holdout`` {theta_rms rad, omega_rms rad/s,
        fit_percent}, ``residual_tests``."""
        return self["baseline"]  # type: ignore[no-any-return]

    @property
    def extended(self) -> Dict[str, Any]:
        """As :attr:`baseline`, for the extended model."""
        return self["extended"]  # type: ignore[no-any-return]

    @property
    def summary(self) -> str:
        """The paragraph that ``sc diagnose`` prints."""
        return self["summary"]  # type: ignore[no-any-return]

    @property
    def candidates(self) -> List[Dict[str, Any]]:
        """Every candidate's first-step score."""
        return self["candidates"]  # type: ignore[no-any-return]

    @property
    def criterion(self) -> Dict[str, Any]:
        """The selection criterion in words, with its thresholds."""
        return self["criterion"]  # type: ignore[no-any-return]

    @property
    def data(self) -> List[Dict[str, Any]]:
        """Each piece of data: name, role (estimation/holdout), samples, span, notes."""
        return self["data"]  # type: ignore[no-any-return]

    @property
    def notes(self) -> List[str]:
        """Remarks."""
        return self["notes"]  # type: ignore[no-any-return]

    @property
    def encoder_zero(self) -> Optional[Dict[str, float]]:
        """The crank-angle encoder's zero that every output-error model estimates, as the
        extended model has it: ``theta_offset_rad`` (what the encoder reads minus the
        mechanical angle, rad) and ``stderr_rad``. None with ``refine=False``."""
        return self.get("encoder_zero")  # type: ignore[no-any-return]

    @property
    def elapsed_s(self) -> float:
        """Wall time, s."""
        return self["elapsed_s"]  # type: ignore[no-any-return]

    def __repr__(self) -> str:
        if "verdict" not in self:
            return super().__repr__()
        return (
            f"DiagnoseReport(verdict={self.verdict!r}, effects={self.effects!r}, "
            f"... {len(self) - 1} more keys)"
        )


class AxisDiagnoseReport(Result):
    """The result of :func:`slidercrank.diagnose_axis`: the report that
    ``sc diagnose --mechanism axis`` writes (docs/formats.md#axis-diagnosis-report-json), as a
    ``dict`` with typed attributes.

    ``report["verdict"]`` and ``report.verdict`` are the same. :attr:`parameters` is the final
    model, an axis parameter object (a plain dict: :class:`Params` holds slider-cranks), which
    ``diagnose_axis(reference=...)`` takes; :attr:`effects` lists the effects found. Nested
    objects are plain dicts and lists with the documented keys; every non-finite number is
    None. Force figures are in N (N m for a rotary axis).

    Parameters
    ----------
    data : Mapping, optional
        The JSON object (as the compiled core or ``json.load`` gives it).

    See Also
    --------
    slidercrank.diagnose_axis : makes one.
    DiagnoseReport : the slider-crank's.

    Examples
    --------
    >>> import numpy as np, slidercrank as sc
    >>> t = np.arange(4000) * 1e-3                            # 4 s at 1 kHz
    >>> q = 0.05 * np.sin(2 * np.pi * 0.5 * t)                # position, m
    >>> u = 2.0 * np.gradient(np.gradient(q, t), t) + 8.0 * np.gradient(q, t)
    >>> r = sc.diagnose_axis({"t": t, "q": q, "force": u}, effects=["viscous_friction"])
    >>> r.mechanism, r.effects, r.effects == r["effects"]
    ('axis', ['viscous_friction'], True)
    >>> round(r.parameters["mechanism"]["m"], 1)             # the mass, kg
    2.0
    """

    #: The keys of every axis report (as ``typing.TypedDict`` names them).
    __required_keys__: ClassVar[FrozenSet[str]] = AxisDiagnoseReportDict.__required_keys__
    #: The keys present only when their stage ran (``known_force``, ``force_timing``,
    #: ``closed_loop``, ``derivative_sensitivity``).
    __optional_keys__: ClassVar[FrozenSet[str]] = AxisDiagnoseReportDict.__optional_keys__

    @property
    def mechanism(self) -> str:
        """Always ``axis``."""
        return self["mechanism"]  # type: ignore[no-any-return]

    @property
    def verdict(self) -> str:
        """``effects_found``, ``no_significant_effect`` or ``unexplained_residual`` (structure
        remains that no catalogue effect explains; the effects found are still listed)."""
        return self["verdict"]  # type: ignore[no-any-return]

    @property
    def summary(self) -> str:
        """The paragraph that ``sc diagnose --mechanism axis`` prints."""
        return self["summary"]  # type: ignore[no-any-return]

    @property
    def effects(self) -> List[str]:
        """The identifiers of the effects found, in the order added."""
        return self["effects"]  # type: ignore[no-any-return]

    @property
    def baseline(self) -> Dict[str, Any]:
        """The inertia-only model: ``parameters`` (an axis parameter object),
        ``heldout_rms_force`` N, ``heldout_rms_velocity`` m/s (None where not simulated)."""
        return self["baseline"]  # type: ignore[no-any-return]

    @property
    def findings(self) -> List[Dict[str, Any]]:
        """The final model's effects in the order added, in the schema the slider-crank's
        report shares: ``effect``, ``parameters``, ``stderr``, ``gain``, ``confounded_with``,
        ``ranked_by``."""
        return self["findings"]  # type: ignore[no-any-return]

    @property
    def extended(self) -> Dict[str, Any]:
        """As :attr:`baseline`, for the final model."""
        return self["extended"]  # type: ignore[no-any-return]

    @property
    def ladder(self) -> List[Dict[str, Any]]:
        """The rungs, inertia only first: ``rung``, ``effects``, ``added``, ``parameters``,
        ``estimates``, ``stderr``, held-out RMS force (N) and velocity (m/s) errors,
        ``delta_bic`` against the rung above, ``n_eff``."""
        return self["ladder"]  # type: ignore[no-any-return]

    @property
    def parameters(self) -> Dict[str, Any]:  # type: ignore[override]
        """The final model: an axis parameter object (docs/formats.md#axis-params-json) as a
        plain dict, the same as ``report["parameters"]``; ``diagnose_axis(reference=...)``
        takes it."""
        return self["parameters"]  # type: ignore[no-any-return]

    @property
    def candidates(self) -> List[Dict[str, Any]]:
        """Every trial: ``step``, ``effect``, ``delta_bic``, ``heldout_rms_force`` (N)."""
        return self["candidates"]  # type: ignore[no-any-return]

    @property
    def reference(self) -> Optional[Dict[str, Any]]:
        """The reference model's structure fitted, value by value against the reference
        (``parameters`` by name with ``value``, ``stderr``, ``published``,
        ``difference_percent``); None without ``reference=``."""
        return self.get("reference")

    @property
    def residual(self) -> Dict[str, Any]:
        """What remains: RMS force errors in and out of sample (N), their ``ratio``,
        ``whiteness``, ``versus_velocity`` and the ``localized`` test."""
        return self["residual"]  # type: ignore[no-any-return]

    @property
    def known_force(self) -> Optional[Dict[str, Any]]:
        """With ``known_force=``: whether the known force explains the residual; else None."""
        return self.get("known_force")

    @property
    def force_timing(self) -> Optional[Dict[str, Any]]:
        """The force read as held over each sample, compared (``held_pays``: rerun with
        ``held_force=True``); None when not compared."""
        return self.get("force_timing")

    @property
    def derivative_sensitivity(self) -> Optional[Dict[str, Any]]:
        """The final model refitted with the cutoff lowered 1.5 times (``cutoff_hz``,
        ``alternate_cutoff_hz``, ``shift`` by column name), its shift in every ``stderr``."""
        return self.get("derivative_sensitivity")

    @property
    def closed_loop(self) -> Optional[Dict[str, Any]]:
        """With the records' controller: the three identification methods on the final
        structure, judged in closed loop, and the ``chosen`` one with its ``reason``; else
        None."""
        return self.get("closed_loop")

    @property
    def data(self) -> Dict[str, Any]:
        """The records (``estimation``, ``validation``), ``held_out``, ``preprocessing``,
        ``known_force``, ``rest_velocity`` (m/s)."""
        return self["data"]  # type: ignore[no-any-return]

    @property
    def notes(self) -> List[str]:
        """Remarks (the readers' notes first, each with its file)."""
        return self["notes"]  # type: ignore[no-any-return]

    @property
    def elapsed_s(self) -> float:
        """Wall time, s."""
        return self["elapsed_s"]  # type: ignore[no-any-return]

    def __repr__(self) -> str:
        if "verdict" not in self or "effects" not in self:
            return super().__repr__()
        return (
            f"AxisDiagnoseReport(verdict={self.verdict!r}, effects={self.effects!r}, "
            f"... {len(self) - 2} more keys)"
        )


class AxisIdentifyResult(Result):
    """The result of :func:`slidercrank.identify_axis`: the JSON object that
    ``sc identify --mechanism axis`` writes (docs/formats.md#axis-identify-result-json), as a
    ``dict`` with typed attributes.

    ``fit["estimates"]`` and ``fit.estimates`` are the same dict. :attr:`parameters` is the
    identified axis parameter object (a plain dict: :class:`Params` holds slider-cranks), which
    :func:`slidercrank.simulate_closed_loop` takes once a ``"controller"`` is added, and
    :func:`slidercrank.diagnose_axis` as ``reference=``. Every non-finite number is None.
    Force figures are in N (N m for a rotary axis).

    Parameters
    ----------
    data : Mapping, optional
        The JSON object (as the compiled core or ``json.load`` gives it).

    See Also
    --------
    slidercrank.identify_axis : makes one.
    IdentifyResult : the slider-crank's.

    Examples
    --------
    >>> import numpy as np, slidercrank as sc
    >>> t = np.arange(4000) * 1e-3                            # 4 s at 1 kHz
    >>> q = 0.05 * np.sin(2 * np.pi * 0.5 * t)                # position, m
    >>> u = 2.0 * np.gradient(np.gradient(q, t), t) + 8.0 * np.gradient(q, t)
    >>> fit = sc.identify_axis({"t": t, "q": q, "force": u}, "viscous_friction")
    >>> fit.method, fit.estimates is fit["estimates"]
    ('idim-ls', True)
    >>> round(fit.estimates["m"], 1), round(fit.parameters["effects"]["viscous_friction"]["f_v"], 1)
    (2.0, 8.0)
    """

    #: The keys of every axis identification (as ``typing.TypedDict`` names them).
    __required_keys__: ClassVar[FrozenSet[str]] = AxisIdentifyResultDict.__required_keys__
    #: The keys present only when they apply (``iterations``, ``converged``, ``closed_loop``,
    #: ``notes``).
    __optional_keys__: ClassVar[FrozenSet[str]] = AxisIdentifyResultDict.__optional_keys__

    _SHOWN: ClassVar[Sequence[str]] = ("method", "estimates", "stderr")

    @property
    def method(self) -> str:
        """``idim-ls``, ``idim-iv`` or ``didim``."""
        return self["method"]  # type: ignore[no-any-return]

    @property
    def parameters(self) -> Dict[str, Any]:  # type: ignore[override]
        """The identified axis parameter object (docs/formats.md#axis-params-json) as a plain
        dict, the same as ``fit["parameters"]``."""
        return self["parameters"]  # type: ignore[no-any-return]

    @property
    def estimates(self) -> Dict[str, float]:
        """Estimates by column name (``m`` kg, ``f_v`` N s/m, ``f_c`` N, ``f_0`` N, ...)."""
        return self["estimates"]  # type: ignore[no-any-return]

    @property
    def stderr(self) -> Dict[str, float]:
        """Standard errors by column name: IDIM-LS's corrected for the residual's
        autocorrelation and widened by its ``derivative_sensitivity``, IDIM-IV's and DIDIM's
        the cluster-robust sandwich over blocks."""
        return self["stderr"]  # type: ignore[no-any-return]

    @property
    def stderr_white(self) -> Dict[str, float]:
        """Classical standard errors (white residual) by column name."""
        return self["stderr_white"]  # type: ignore[no-any-return]

    @property
    def rms_force(self) -> float:
        """RMS force residual of the method, N (DIDIM: the simulated closed loop's)."""
        return self["rms_force"]  # type: ignore[no-any-return]

    @property
    def samples(self) -> int:
        """Samples fitted (moving, after the preprocessing)."""
        return self["samples"]  # type: ignore[no-any-return]

    @property
    def rest_velocity(self) -> float:
        """Samples slower than this, m/s, were left out (at rest)."""
        return self["rest_velocity"]  # type: ignore[no-any-return]

    @property
    def preprocessing(self) -> Dict[str, Any]:
        """The preprocessing (low-pass order and cutoff, decimation, trimmed edges, ...)."""
        return self["preprocessing"]  # type: ignore[no-any-return]

    @property
    def files(self) -> List[Dict[str, Any]]:
        """The input records."""
        return self["files"]  # type: ignore[no-any-return]

    @property
    def iterations(self) -> List[Dict[str, Any]]:
        """IDIM-IV and DIDIM: the iterations (``estimates``, ``rms_force`` N); [] for
        IDIM-LS."""
        return self.get("iterations", [])  # type: ignore[no-any-return]

    @property
    def converged(self) -> Optional[bool]:
        """IDIM-IV and DIDIM: whether the estimate stopped moving within the iteration limit;
        None for IDIM-LS."""
        return self.get("converged")

    @property
    def derivative_sensitivity(self) -> Optional[Dict[str, Any]]:
        """IDIM-LS: the fit repeated with the cutoff lowered 1.5 times (``cutoff_hz``,
        ``alternate_cutoff_hz``, ``shift`` by column name), its shift in ``stderr``; None for
        IDIM-IV and DIDIM."""
        return self.get("derivative_sensitivity")

    @property
    def closed_loop(self) -> List[Dict[str, Any]]:
        """With a controller in ``params``: the estimate simulated in closed loop on each
        record (``rms_position`` m, ``rms_force`` N, ...); [] without."""
        return self.get("closed_loop", [])  # type: ignore[no-any-return]

    @property
    def notes(self) -> List[str]:
        """Remarks (the readers' notes first); [] when there is none."""
        return self.get("notes", [])  # type: ignore[no-any-return]

    @property
    def elapsed_s(self) -> float:
        """Wall time, s."""
        return self["elapsed_s"]  # type: ignore[no-any-return]
