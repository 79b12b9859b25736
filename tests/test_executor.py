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


# -- issue 18: settings in every record, one run per file, no orphans ---------------------

import functools
import signal
import subprocess
import sys
import textwrap
import time

from graspopt._checks import GraspoptError
from graspopt.executor import settings_hash


def scaled(key, scale=1):
    return {"value": key * scale}


def test_records_are_keyed_by_their_settings(tmp_path):
    # was: keyed by seed only, so a rerun with other settings silently reused old records
    path = tmp_path / "study.jsonl"
    first = run_resumable(functools.partial(scaled, scale=2), [1, 2], path, scheduler="serial")
    assert {r["value"] for r in first.values()} == {2, 4}
    hashes = {json.loads(line)["settings"] for line in path.read_text().splitlines()}
    assert hashes == {settings_hash(functools.partial(scaled, scale=2))}
    with pytest.raises(GraspoptError, match=r"study.jsonl: 2 records were computed with other settings .*on_mismatch='recompute'"):
        run_resumable(functools.partial(scaled, scale=3), [1, 2], path, scheduler="serial")
    with pytest.raises(GraspoptError, match="other settings"):
        run_resumable(functools.partial(scaled, scale=2), [1, 2], path, scheduler="serial", settings={"n_faces": 500})
    again = run_resumable(functools.partial(scaled, scale=3), [1, 2], path, scheduler="serial", on_mismatch="recompute")
    assert {r["value"] for r in again.values()} == {3, 6}
    # the new settings own the file now; the old records are still there, never reused
    assert run_resumable(functools.partial(scaled, scale=3), [1, 2, 3], path, scheduler="serial")["3"]["value"] == 9
    assert len(path.read_text().splitlines()) == 5
    assert {r["value"] for r in read_results(path, settings_hash(functools.partial(scaled, scale=2))).values()} == {2, 4}


def test_records_of_a_version_without_hashes_are_refused(tmp_path):
    path = tmp_path / "old.jsonl"
    path.write_text('{"key": 1, "value": 1}\n')
    with pytest.raises(GraspoptError, match=r"old.jsonl: 1 records .*hash None"):
        run_resumable(scaled, [1], path, scheduler="serial")


def test_a_second_run_on_the_same_file_is_refused(tmp_path):
    # was: two runs on one output computed and wrote everything twice
    import fcntl

    path = tmp_path / "busy.jsonl"
    with path.open("a") as holder:
        fcntl.flock(holder.fileno(), fcntl.LOCK_EX)
        with pytest.raises(GraspoptError, match="busy.jsonl: another study is running on this file"):
            run_resumable(scaled, [1], path, scheduler="serial")
    assert run_resumable(scaled, [1], path, scheduler="serial")["1"]["value"] == 1


def test_pool_workers_die_with_their_parent(tmp_path):
    # was: after kill -9 of the parent the pool's workers ran on as orphans for minutes
    pids = tmp_path / "pids"
    pids.mkdir()
    script = tmp_path / "study.py"
    script.write_text(textwrap.dedent(f"""
        import os, time
        from graspopt.executor import run_resumable

        def slow(key):
            open(os.path.join({str(pids)!r}, str(os.getpid())), "w").close()
            time.sleep(120)
            return {{}}

        if __name__ == "__main__":
            run_resumable(slow, [1, 2], {str(tmp_path / "r.jsonl")!r}, n_jobs=2)
    """))
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    parent = subprocess.Popen([sys.executable, str(script)], env={**os.environ, "PYTHONPATH": root})
    try:
        deadline = time.time() + 60
        while len(os.listdir(pids)) < 2 and time.time() < deadline:
            time.sleep(0.2)
        workers = [int(name) for name in os.listdir(pids)]
        assert len(workers) == 2
        parent.send_signal(signal.SIGKILL)
        parent.wait()

        def alive(pid):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return False
            try:  # a zombie waiting for init to reap it is gone too
                with open(f"/proc/{pid}/stat") as stat:
                    return stat.read().split(")")[-1].split()[0] != "Z"
            except FileNotFoundError:
                return False

        deadline = time.time() + 15
        while any(alive(pid) for pid in workers) and time.time() < deadline:
            time.sleep(0.2)
        assert not any(alive(pid) for pid in workers)
    finally:
        if parent.poll() is None:
            parent.kill()
        for name in os.listdir(pids):
            try:
                os.kill(int(name), signal.SIGKILL)
            except ProcessLookupError:
                pass
