"""Studies over many items (parts, seeds) on a pluggable executor, resumable from JSON lines.

:func:`run_resumable` maps a function over keys and appends one JSON line per key to a file
*as each one finishes*, so a crash loses only the items in flight; a rerun reads the file and
skips the keys already done. The map runs

* in this process (``scheduler="serial"``),
* on a joblib process pool on this machine (the default, ``n_jobs`` workers), or
* on a Dask cluster: a ``distributed.Client``, or a scheduler address such as
  ``"tcp://10.0.0.5:8786"``, when one machine is not enough.

Only this process writes the file, whatever the executor, and it holds an exclusive
``fcntl.flock`` on it for the whole run: a second run on the same file is refused at once
instead of computing and writing everything twice. An item whose function raises is
recorded with its ``"error"`` (the study goes on) and retried by the next run.

Every record carries ``"settings"``, a hash of everything that changes it: the function's
name, the arguments bound by a ``functools.partial`` and the ``settings=`` the caller
passes. A rerun reuses only records of the same hash; records of other settings are refused
(``on_mismatch="refuse"``, the default, naming the file and both hashes) or recomputed
(``on_mismatch="recompute"``). The pool's workers watch their parent and exit within about a
second when it dies (``kill -9`` included), instead of running on as orphans.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import json
import os
import threading
import time
import traceback
from pathlib import Path

from ._checks import GraspoptError

__all__ = ["run_resumable", "read_results", "settings_hash", "MISMATCH_POLICIES"]

#: What :func:`run_resumable` does with records computed under other settings.
MISMATCH_POLICIES = ("refuse", "recompute")


def _name(function):
    if isinstance(function, functools.partial):
        return _name(function.func)
    return f"{getattr(function, '__module__', '?')}.{getattr(function, '__qualname__', type(function).__name__)}"


def _jsonable(value):
    try:
        json.dumps(value, sort_keys=True)
        return value
    except (TypeError, ValueError):
        return f"<{type(value).__name__}>"


def settings_hash(function, settings=None) -> str:
    """The 16-hex-digit hash keying a study's records: function, partial arguments, settings.

    Parameters
    ----------
    function : callable
        Its module and qualified name count; for a ``functools.partial`` also its bound
        positional and keyword arguments (JSON-serialisable ones by value, others by type
        name: pass those as ``settings``).
    settings : dict, optional
        JSON-serialisable settings that change the records (sizes, tolerances, versions).

    Examples
    --------
    >>> import functools
    >>> def area(key, scale=1.0):
    ...     return {"area": key * scale}
    >>> settings_hash(area) == settings_hash(area, None)
    True
    >>> settings_hash(functools.partial(area, scale=2.0)) != settings_hash(functools.partial(area, scale=3.0))
    True
    """
    described = {"function": _name(function), "settings": settings}
    layers = []
    while isinstance(function, functools.partial):
        layers.append({"args": [_jsonable(a) for a in function.args],
                       "keywords": {k: _jsonable(v) for k, v in sorted(function.keywords.items())}})
        function = function.func
    if layers:
        described["partial"] = layers
    try:
        text = json.dumps(described, sort_keys=True)
    except (TypeError, ValueError):
        raise GraspoptError("settings: expected a JSON-serialisable dict of the study's settings") from None
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _key_id(key) -> str:
    return json.dumps(key, sort_keys=True)


def _parse(text):
    """Every well-formed record of a JSON-lines text (a truncated last line is skipped)."""
    records = []
    for line in text.splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and "key" in record:
            records.append(record)
    return records


def _finished(records, settings):
    return {
        _key_id(record["key"]): record
        for record in records
        if "error" not in record and (settings is None or record.get("settings") == settings)
    }


def read_results(path, settings=None) -> dict:
    """Finished records of a JSON-lines results file, by key.

    Parameters
    ----------
    path : str or os.PathLike
        The file; missing means nothing is done yet.
    settings : str, optional
        Only records of this :func:`settings_hash`; default every record.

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
    if not path.exists():
        return {}
    return _finished(_parse(path.read_text(encoding="utf-8", errors="replace")), settings)


_WATCHING = False


def _watch_parent(parent):
    """In a pool worker: exit as soon as the process that started the study is gone."""
    global _WATCHING
    if _WATCHING or parent is None or os.getpid() == parent:
        return
    _WATCHING = True

    def watch():
        while True:
            if os.getppid() != parent:  # reparented: the study's process died
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, name="graspopt-parent-watch", daemon=True).start()


def _call(function, key, settings=None, parent=None) -> dict:
    _watch_parent(parent)
    try:
        return {"key": key, "settings": settings, **function(key)}
    except Exception as error:  # an item's failure is data; the study goes on
        return {
            "key": key,
            "settings": settings,
            "error": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc(),
        }


def _joblib_results(function, keys, n_jobs, settings):
    try:
        from joblib import Parallel, delayed
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise ImportError("parallel studies need joblib; install `pip install graspopt[distributed]`") from error
    parent = os.getpid()
    return Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
        delayed(_call)(function, key, settings, parent) for key in keys
    )


def _dask_results(function, keys, scheduler, settings):
    try:
        from distributed import Client, as_completed
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise ImportError("Dask studies need distributed; install `pip install graspopt[distributed]`") from error
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures = client.map(_call, [function] * len(keys), keys, [settings] * len(keys), pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        if client is not scheduler:
            client.close()


def _lock(stream, path):
    try:
        fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        stream.close()
        raise GraspoptError(
            f"{path}: another study is running on this file (it holds the lock); wait for it to finish "
            "or give this run another output file"
        ) from None


def run_resumable(
    function, keys, path, scheduler=None, n_jobs=-1, progress=None, settings=None, on_mismatch="refuse"
) -> dict:
    """Map ``function`` over ``keys``, appending each result to a JSON-lines file as it finishes.

    Parameters
    ----------
    function : callable
        ``function(key) -> dict`` of JSON-serialisable values; picklable (a module-level
        function) for the process and Dask executors.
    keys : sequence
        JSON-serialisable keys (e.g. part seeds).
    path : str or os.PathLike
        Results file; keys already recorded there without an error *under the same settings*
        are skipped. Locked (``fcntl.flock``) for the whole run.
    scheduler : None, "joblib", "serial", str or distributed.Client
        ``None``/``"joblib"``: a joblib process pool; ``"serial"``: this process; any other
        string: the address of a Dask scheduler; or a ``distributed.Client``.
    n_jobs : int
        Workers of the joblib pool (``-1``: one per core).
    progress : callable, optional
        Called with each new record as it is written.
    settings : dict, optional
        JSON-serialisable settings that change the records beyond the function and its
        ``functools.partial`` arguments (see :func:`settings_hash`).
    on_mismatch : {"refuse", "recompute"}
        When the file's latest record was made under other settings (or by a version
        without settings hashes): ``"refuse"`` raises a :class:`GraspoptError` naming the
        file and both hashes before any work; ``"recompute"`` leaves the old records in the
        file, unused, and computes every key not yet done under the current settings (which
        then own the file). Records are only ever reused under their own settings.

    Returns
    -------
    records : dict
        ``{json.dumps(key): record}`` of every key finished without error under the current
        settings, old and new.

    Raises
    ------
    GraspoptError
        Another run holds the file's lock; records of other settings with
        ``on_mismatch="refuse"``.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "squares.jsonl")
    >>> square = lambda k: {"square": k * k}
    >>> done = run_resumable(square, [1, 2, 3], path, scheduler="serial")
    >>> sorted(record["square"] for record in done.values())
    [1, 4, 9]
    >>> run_resumable(square, [1, 2, 3], path, scheduler="serial") == done   # nothing left to run
    True
    >>> run_resumable(square, [1, 2, 3], path, scheduler="serial", settings={"m": 10})
    Traceback (most recent call last):
    ...
    graspopt._checks.GraspoptError: ...squares.jsonl: 3 records were computed with other settings ...
    """
    if on_mismatch not in MISMATCH_POLICIES:
        raise GraspoptError(f"on_mismatch: expected one of {MISMATCH_POLICIES}, got {on_mismatch!r}")
    current = settings_hash(function, settings)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a+", encoding="utf-8", errors="replace") as stream:
        _lock(stream, path)
        stream.seek(0)
        text = stream.read()
        everything = _parse(text)
        others = [r for r in everything if r.get("settings") != current and "error" not in r]
        # the file belongs to the settings of its latest record: after a recompute the new
        # settings own it and later runs with them are not refused
        if others and everything[-1].get("settings") != current and on_mismatch == "refuse":
            found = sorted({str(r.get("settings")) for r in others})
            raise GraspoptError(
                f"{path}: {len(others)} records were computed with other settings (hash {', '.join(found)}; "
                f"this run: {current}); give this run another file, delete the old one, or pass "
                "on_mismatch='recompute' to compute every key anew"
            )
        records = _finished(everything, current)
        todo = [key for key in keys if _key_id(key) not in records]
        if not todo:
            return records
        if text and not text.endswith("\n"):  # a crash cut the last line: end it so it stays apart
            stream.write("\n")
            stream.flush()
        if function is None:
            raise GraspoptError(f"function: {len(todo)} keys are not done in {path}, so a function is needed")
        if scheduler is None or scheduler == "joblib":
            results = _joblib_results(function, todo, n_jobs, current)
        elif scheduler == "serial":
            results = (_call(function, key, current) for key in todo)
        else:
            results = _dask_results(function, todo, scheduler, current)
        for record in results:
            stream.write(json.dumps(record) + "\n")
            stream.flush()
            if "error" not in record:
                records[_key_id(record["key"])] = record
            if progress is not None:
                progress(record)
        os.fsync(stream.fileno())
    return records
