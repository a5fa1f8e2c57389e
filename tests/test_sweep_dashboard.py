"""The dask backend's LocalCluster: no dashboard, no dashboard link and no HTTP port open.

``dashboard_address=None`` alone turns off the Bokeh dashboard but leaves distributed's HTTP
server listening on the scheduler (port 8787) and on every worker (dask/distributed issues 7207 and
8136); twmr_drake.analysis.sweeps closes them.  The ports are probed with plain TCP connections to
127.0.0.1, where the cluster listens.
"""

import socket
import urllib.request

import pytest

pytest.importorskip("distributed")

from twmr_drake.analysis import sweeps  # noqa: E402


def refused(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(5)
        return s.connect_ex(("127.0.0.1", port)) != 0


def worker_http(dask_worker):
    """(HTTP port, service names) of a worker, run there by client.run."""
    return dask_worker.http_server.port, sorted(dask_worker.services)


@pytest.fixture(scope="module")
def cluster_client():
    cluster, client = sweeps._local_cluster(1)
    yield cluster, client
    client.close()
    cluster.close()


def test_no_dashboard_link_or_service(cluster_client):
    cluster, client = cluster_client
    assert cluster.dashboard_link == ""
    assert client.dashboard_link == ""
    assert "dashboard" not in client.scheduler_info()["services"]
    assert cluster.scheduler.services == {}


def test_no_http_port_is_open(cluster_client):
    cluster, client = cluster_client
    port = cluster.scheduler.http_server.port  # where distributed had started it
    assert port > 0 and refused(port)
    with pytest.raises(OSError):
        urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=5)
    workers = client.run(worker_http)
    assert len(workers) == 1
    for http_port, services in workers.values():
        assert services == [] and http_port > 0 and refused(http_port)


def test_the_control_a_plain_local_cluster_does_listen():
    """The probe above can fail: distributed's own LocalCluster(dashboard_address=None) listens."""
    from distributed import LocalCluster

    cluster = LocalCluster(
        n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None
    )  # no workers: only the scheduler, in this process
    try:
        port = cluster.scheduler.http_server.port
        assert not refused(port) and "dashboard" in cluster.scheduler.services
    finally:
        cluster.close()


def test_the_cluster_runs_tasks(cluster_client):
    _, client = cluster_client
    assert client.submit(pow, 2, 10).result() == 1024
