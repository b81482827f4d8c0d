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

Trace paths must then name files that every worker can read (a shared file system); dicts of
numpy arrays are sent to the workers with the task instead.
"""

from typing import Any, List, Optional, Sequence

from slidercrank._slidercrank import identify

__all__ = ["identify_many"]


def _one(item: Any, options: dict) -> Any:
    return identify(item, **options)


def identify_many(
    items: Sequence[Any], client: Optional[Any] = None, **options: Any
) -> List[Any]:
    """Identify every item of ``items`` with the same ``options`` (those of
    :func:`slidercrank.identify`), in order.

    Args:
        items: Traces (paths or dicts of arrays) or lists of traces, one item per mechanism.
        client: A ``dask.distributed.Client``; None runs serially in this process.
        **options: Passed to :func:`slidercrank.identify` (``method``, ``seed``, ``free`` ...).

    Returns:
        One identify() result per item, in the order of ``items``.

    Raises:
        TypeError: ``items`` is a str or a dict (one trace: pass ``[trace]``).
        Whatever :func:`slidercrank.identify` raises for an item (re-raised from the worker).
    """
    if isinstance(items, (str, bytes, dict)):
        raise TypeError(
            "items must be a sequence of traces (or of lists of traces), one per mechanism; "
            "for a single trace pass [trace]"
        )
    items = list(items)
    if client is None:
        return [_one(item, options) for item in items]
    futures = client.map(_one, items, options=options, pure=False)
    return client.gather(futures)
