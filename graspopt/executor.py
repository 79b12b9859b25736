"""Studies over many items (parts, seeds) on a pluggable executor, resumable from JSON lines.

:func:`run_resumable` maps a function over keys and appends one JSON line per key to a file
*as each one finishes*, so a crash loses only the items in flight; a rerun reads the file and
skips the keys already done. The map runs

* in this process (``scheduler="serial"``),
* on a joblib process pool on this machine (the default, ``n_jobs`` workers), or
* on a Dask cluster: a ``distributed.Client``, or a scheduler address such as
  ``"tcp://10.0.0.5:8786"``, when one machine is not enough.

Only this process writes the file, whatever the executor, so no locking is needed. An item
whose function raises is recorded with its ``"error"`` (the study goes on) and retried by the
next run.
"""

from __future__ import annotations

import json
import traceback
from pathlib import Path

__all__ = ["run_resumable", "read_results"]


def _key_id(key) -> str:
    return json.dumps(key, sort_keys=True)


def read_results(path) -> dict:
    """Finished records of a JSON-lines results file, by key.

    Parameters
    ----------
    path : str or os.PathLike
        The file; missing means nothing is done yet.

    Returns
    -------
    records : dict
        ``{json.dumps(key): record}`` of the records without an ``"error"``; a truncated last
        line (a crash while writing) is ignored.

    Examples
    --------
    >>> read_results("no-such-file.jsonl")
    {}
    """
    path = Path(path)
    records = {}
    if not path.exists():
        return records
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and "key" in record and "error" not in record:
            records[_key_id(record["key"])] = record
    return records


def _call(function, key) -> dict:
    try:
        return {"key": key, **function(key)}
    except Exception as error:  # an item's failure is data; the study goes on
        return {"key": key, "error": f"{type(error).__name__}: {error}", "traceback": traceback.format_exc()}


def _joblib_results(function, keys, n_jobs):
    try:
        from joblib import Parallel, delayed
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise ImportError("parallel studies need joblib; install `pip install graspopt[distributed]`") from error
    return Parallel(n_jobs=n_jobs, return_as="generator_unordered")(delayed(_call)(function, key) for key in keys)


def _dask_results(function, keys, scheduler):
    try:
        from distributed import Client, as_completed
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise ImportError("Dask studies need distributed; install `pip install graspopt[distributed]`") from error
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures = client.map(_call, [function] * len(keys), keys, pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        if client is not scheduler:
            client.close()


def run_resumable(function, keys, path, scheduler=None, n_jobs=-1, progress=None) -> dict:
    """Map ``function`` over ``keys``, appending each result to a JSON-lines file as it finishes.

    Parameters
    ----------
    function : callable
        ``function(key) -> dict`` of JSON-serialisable values; picklable (a module-level
        function) for the process and Dask executors.
    keys : sequence
        JSON-serialisable keys (e.g. part seeds).
    path : str or os.PathLike
        Results file; keys already recorded there without an error are skipped.
    scheduler : None, "joblib", "serial", str or distributed.Client
        ``None``/``"joblib"``: a joblib process pool; ``"serial"``: this process; any other
        string: the address of a Dask scheduler; or a ``distributed.Client``.
    n_jobs : int
        Workers of the joblib pool (``-1``: one per core).
    progress : callable, optional
        Called with each new record as it is written.

    Returns
    -------
    records : dict
        ``{json.dumps(key): record}`` of every key finished without error, old and new.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "squares.jsonl")
    >>> done = run_resumable(lambda k: {"square": k * k}, [1, 2, 3], path, scheduler="serial")
    >>> sorted(record["square"] for record in done.values())
    [1, 4, 9]
    >>> run_resumable(None, [1, 2, 3], path, scheduler="serial") == done   # nothing left to run
    True
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    records = read_results(path)
    todo = [key for key in keys if _key_id(key) not in records]
    if not todo:
        return records
    if scheduler is None or scheduler == "joblib":
        results = _joblib_results(function, todo, n_jobs)
    elif scheduler == "serial":
        results = (_call(function, key) for key in todo)
    else:
        results = _dask_results(function, todo, scheduler)
    with path.open("a+") as stream:
        stream.seek(0, 2)
        if stream.tell() > 0:
            stream.seek(stream.tell() - 1)
            if stream.read(1) != "\n":  # a crash cut the last line: end it so it stays apart
                stream.write("\n")
        for record in results:
            stream.write(json.dumps(record) + "\n")
            stream.flush()
            if "error" not in record:
                records[_key_id(record["key"])] = record
            if progress is not None:
                progress(record)
    return records
