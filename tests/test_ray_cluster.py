"""Ray on a local two-node cluster (``ray start --head`` plus a second node on this machine, each with its own
ports and temp dir under /tmp, always stopped): tasks reach both nodes, and a sweep over the cluster through
the project's Ray executor gives the serial sweep's numbers."""
from __future__ import annotations

from pathlib import Path

import pytest

from neurodob.experiments import sweep as sw
from neurodob.experiments.sweep.ray_cluster import local_ray_cluster, processes_under

pytestmark = pytest.mark.slow   # starts and stops a cluster (about 15 s)


@pytest.fixture(scope="module")
def cluster():
    import ray  # noqa: F401 - in the test extra: the cluster is tested on every full run, never skipped

    with local_ray_cluster(nodes=2, cpus_per_node=1) as address:
        yield address


def _parent_of(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def test_the_cluster_has_two_nodes_and_tasks_run_on_both(cluster):
    import ray

    def node_of(wait_s):   # nested: Ray ships it by value (the workers cannot import this test module)
        import time

        import ray as r
        time.sleep(wait_s)
        return r.get_runtime_context().get_node_id()

    ray.init(address=cluster, log_to_driver=False)
    try:
        assert len([n for n in ray.nodes() if n["Alive"]]) == 2
        assert ray.cluster_resources()["CPU"] == 2.0
        f = ray.remote(num_cpus=1)(node_of)
        assert len(set(ray.get([f.remote(0.5) for _ in range(4)]))) == 2   # one CPU each: both nodes take work
    finally:
        ray.shutdown()


def test_a_sweep_over_the_two_node_cluster_gives_the_serial_numbers(cluster, tmp_path):
    cfg = sw.sweep_config_from_dict({"name": "cluster", "roads": ["map2"], "controllers": ["lqr", "lqr-ff"],
                                     "seeds": [0, 1], "duration_s": 3.0})
    a = sw.run_sweep(cfg, tmp_path / "serial", executor="serial", progress=False, summary=False)
    raylets = set()

    def where(rec):   # while the job runs its worker is alive: its parent is its node's raylet
        raylets.add(_parent_of(rec["timing"]["pid"]))

    b = sw.run_sweep(cfg, tmp_path / "ray", executor="ray", address=cluster, progress=False, summary=False,
                     on_result=where)
    assert a["ran"] == b["ran"] == 4 and a["errors"] == b["errors"] == 0
    serial = {r["run_id"]: r["metrics"] for r in sw.read_results(tmp_path / "serial" / sw.RESULTS_FILE)}
    ray_ = {r["run_id"]: r["metrics"] for r in sw.read_results(tmp_path / "ray" / sw.RESULTS_FILE)}
    assert serial == ray_ and all(m["duration_s"] == 3.0 for m in serial.values())
    assert len(raylets) == 2   # the runs went to both nodes
    assert all(b"raylet" in Path(f"/proc/{p}/cmdline").read_bytes() for p in raylets)


def test_the_cluster_is_stopped_and_its_folder_removed_even_when_the_body_fails():
    import ray  # noqa: F401

    before = set(Path("/tmp").glob("ndray*"))   # the module's cluster is one of them
    with pytest.raises(RuntimeError, match="the body failed"):
        with local_ray_cluster(nodes=2) as address:
            host, port = address.split(":")
            (root,) = set(Path("/tmp").glob("ndray*")) - before
            assert host == "127.0.0.1" and int(port) > 0 and len(processes_under(root)) >= 4
            raise RuntimeError("the body failed")
    assert processes_under(root) == [] and not root.exists()
