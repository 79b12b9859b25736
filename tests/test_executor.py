"""The resumable study runner: resume after a crash, joblib pool, two-worker Dask cluster."""

import json
import os

import pytest

from graspopt.executor import read_results, run_resumable


def counting_square(marker_dir):
    """A square function that leaves one marker file per call (works across processes)."""

    def square(key):
        with open(os.path.join(marker_dir, f"{key}-{os.getpid()}-{os.urandom(4).hex()}"), "w"):
            pass
        if key == 13:
            raise RuntimeError("unlucky part")
        return {"square": key * key, "pid": os.getpid()}

    return square


def calls(marker_dir):
    return sorted(int(name.split("-")[0]) for name in os.listdir(marker_dir))


def test_rerun_resumes_after_a_crash(tmp_path):
    markers = tmp_path / "calls"
    markers.mkdir()
    path = tmp_path / "results.jsonl"
    square = counting_square(str(markers))
    run_resumable(square, [1, 2, 3], path, scheduler="serial")
    # a crash while writing the fourth record leaves a truncated line behind
    with path.open("a") as stream:
        stream.write('{"key": 4, "squ')
    done = run_resumable(square, [1, 2, 3, 4, 5, 13], path, scheduler="serial")
    assert calls(markers) == [1, 2, 3, 4, 5, 13]  # 1-3 were not recomputed
    assert {record["key"]: record["square"] for record in done.values()} == {1: 1, 2: 4, 3: 9, 4: 16, 5: 25}
    errors = [json.loads(line) for line in path.read_text().splitlines()[4:] if '"error"' in line]
    assert len(errors) == 1 and errors[0]["key"] == 13 and "unlucky part" in errors[0]["error"]
    # the failed key is retried by the next run, the finished ones are not
    run_resumable(square, [1, 2, 3, 4, 5, 13], path, scheduler="serial")
    assert calls(markers) == [1, 2, 3, 4, 5, 13, 13]
    assert set(read_results(path)) == {"1", "2", "3", "4", "5"}


def test_joblib_pool_writes_every_key(tmp_path):
    markers = tmp_path / "calls"
    markers.mkdir()
    done = run_resumable(counting_square(str(markers)), list(range(6)), tmp_path / "r.jsonl", n_jobs=2)
    assert sorted(record["square"] for record in done.values()) == [0, 1, 4, 9, 16, 25]
    assert calls(markers) == list(range(6))


def test_two_worker_local_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    markers = tmp_path / "calls"
    markers.mkdir()
    path = tmp_path / "dask.jsonl"
    square = counting_square(str(markers))
    run_resumable(square, [0, 1], path, scheduler="serial")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        done = run_resumable(square, list(range(8)), path, scheduler=client)
        worker_pids = set(client.run(os.getpid).values())
    assert sorted(record["square"] for record in done.values()) == [k * k for k in range(8)]
    assert calls(markers) == list(range(8))  # 0 and 1 came from the first run
    new_pids = {record["pid"] for record in done.values() if record["key"] >= 2}
    assert new_pids <= worker_pids and os.getpid() not in new_pids
