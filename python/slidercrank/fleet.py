"""Fleet identification: many mechanisms, many traces, one call, serially or on a Dask cluster.

A production line has many slider-cranks and each one records traces. ``identify_many`` runs
:func:`slidercrank.identify` once per item (a trace, or a list of traces of one mechanism)
with the same options. Without a client it runs them one after another in this process;
given a ``dask.distributed.Client`` it maps them over the cluster's workers. Every item is an
independent, seeded, deterministic computation, so the results equal the serial ones bit for
bit (``elapsed_s`` apart), whatever the number of workers.

On a real cluster, start a scheduler and workers on machines where ``pip install slidercrank``
has been done (``dask scheduler``; ``dask worker tcp://SCHEDULER:8786 --nthreads 1`` on each
node; one thread per worker process, since sc parallelises each identification itself with
rayon), then::

    from dask.distributed import Client
    from slidercrank.fleet import identify_many
    client = Client("tcp://SCHEDULER:8786")
    results = identify_many(paths, client=client, method="rga", seed=0)

Trace paths must then name files that every worker can read (a shared file system); a
:class:`slidercrank.Trace` or a dict of numpy arrays is sent to the workers with the task
instead (both pickle), and the results come back as :class:`slidercrank.IdentifyResult`.
"""

import os
from collections.abc import Mapping
from typing import Any, Dict, List, Optional, Sequence

from slidercrank._api import identify
from slidercrank._objects import IdentifyResult

__all__ = ["identify_many"]


def _one(item: Any, options: Dict[str, Any]) -> IdentifyResult:
    return identify(item, **options)


def identify_many(
    items: Sequence[Any], client: Optional[Any] = None, **options: Any
) -> List[IdentifyResult]:
    """Identify every item of ``items`` with the same options, in order.

    Parameters
    ----------
    items : sequence
        One item per mechanism: a trace (a :class:`slidercrank.Trace`, a CSV path or a dict
        of arrays) or a list of traces of that mechanism, fitted together.
    client : dask.distributed.Client, optional
        The cluster to map the items over; None runs them one after another in this process.
    **options
        Keyword arguments of :func:`slidercrank.identify` (``method``, ``seed``, ``free``,
        ``params``, ...), the same for every item.

    Returns
    -------
    list of IdentifyResult
        One :func:`slidercrank.identify` result per item, in the order of ``items``; equal,
        bit for bit (``elapsed_s`` apart), whether run serially or on a cluster.

    Raises
    ------
    TypeError
        ``items`` is one trace (a str, path, dict or Trace): pass ``[trace]``.
    Exception
        Whatever :func:`slidercrank.identify` raises for an item (re-raised from the worker).

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank.fleet import identify_many
    >>> fleet = []
    >>> for m3 in (0.5, 0.7):                       # two slider masses, kg
    ...     p = sc.paper_params()
    ...     p["mechanism"]["m3"] = m3
    ...     fleet.append(sc.simulate(p, t_end=0.5))
    >>> [round(r.estimate["m3"], 6) for r in identify_many(fleet, method="rls")]
    [0.5, 0.7]
    """
    if isinstance(items, (str, bytes, os.PathLike, Mapping)):
        raise TypeError(
            "items must be a sequence of traces (or of lists of traces), one per mechanism; "
            "for a single trace pass [trace]"
        )
    items = list(items)
    if client is None:
        return [_one(item, options) for item in items]
    futures = client.map(_one, items, options=options, pure=False)
    return list(client.gather(futures))
