"""slidercrank.fleet: many identifications, serially and on a Dask LocalCluster of 2 worker
processes, with results equal bit for bit."""

import pytest

import slidercrank as sc
from slidercrank.fleet import identify_many

distributed = pytest.importorskip("distributed")


def _fleet():
    """Four mechanisms: the paper's, with different slider masses, each one trace."""
    out = []
    for m3 in (0.5, 0.6, 0.7, 0.8):
        p = sc.paper_params()
        p["mechanism"]["m3"] = m3
        run = sc.simulate(p, t_end=1.0)
        out.append({k: run[k] for k in ("t", "theta", "omega", "alpha", "iq")})
    return out


def _strip(result):
    return {k: v for k, v in result.items() if k != "elapsed_s"}


def test_serial_and_cluster_agree_bit_for_bit():
    traces = _fleet()
    options = {"method": "rga", "seed": 3}
    serial = identify_many(traces, **options)
    assert [round(r["estimate"]["m3"], 6) for r in serial] == [0.5, 0.6, 0.7, 0.8]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        remote = identify_many(traces, client=client, **options)
        # Trace objects travel to the workers too (they pickle), results come back typed.
        objects = identify_many([sc.Trace.from_dict(t) for t in traces], client=client, **options)
    assert [_strip(r) for r in remote] == [_strip(r) for r in serial]
    assert [_strip(r) for r in objects] == [_strip(r) for r in serial]
    assert {type(r) for r in remote + objects} == {sc.IdentifyResult}


def test_errors_reach_the_caller():
    with pytest.raises(TypeError, match="one per mechanism"):
        identify_many("data/paper_sec52.csv")
    with pytest.raises(ValueError, match="unknown parameter"):
        identify_many(_fleet()[:1], free=["m9"])
