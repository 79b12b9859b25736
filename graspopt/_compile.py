"""When the numba kernels compile: a first run on a cold cache that does not look like a hang.

numba compiles graspopt's kernels on first use and caches the machine code on disk
(``cache=True``); a cold cache costs about a minute of CPU, which a first ``graspopt plan``
used to spend in silence. This module decides what a run does about it (private; the
command line and :func:`graspopt.quality.compiled_kernels` ask it):

* the cache is *warm* when a stamp beside numba's cache holds the hash of the kernel sources
  (:func:`kernel_stamp`), written after every kernel compiled (``graspopt warmup``, the test
  suite's warm-up, or the background compile below);
* on a cold cache (:func:`prepare_kernels`), the kernels a plan cannot do without (the clamp
  checks' proofs and distances, about a third of the compile time) compile in a few parallel
  processes while a line on stderr says so; the SDQM and LBW kernels, which have numpy twins
  giving the same values, compile in one detached background process at low priority, and
  until its stamp appears :func:`numpy_until_warm` tells the quality module to use the numpy
  paths. The next run loads everything from the cache.

``GRASPOPT_KERNELS`` chooses: ``auto`` (the default: the above), ``1`` (compile each kernel in
this process on first use, as numba does; the test suite's setting), ``0`` (no compiled
SDQM/LBW kernels at all: the numpy paths).

Examples
--------
>>> from graspopt._compile import kernel_stamp
>>> stamp, digest = kernel_stamp()
>>> stamp.name, len(digest)
('graspopt-kernels.stamp', 128)
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["KERNEL_SOURCES", "COMPILE_SECONDS", "kernel_mode", "kernel_stamp", "kernels_warm", "prepare_kernels",
           "numpy_until_warm", "compile_groups", "warm_up"]

#: The modules with numba kernels (``cache=True``), relative to the package.
KERNEL_SOURCES = ("_sdqm_core.py", "_kernels.py", "_search_kernels.py", "_distances.py", "_wrench_depth.py",
                  "constraints/_proofs.py")

#: CPU seconds of each group of :mod:`graspopt._warmup` on a cold cache (measured on a 2-core
#: x86-64 machine, numba 0.68): what the notice on stderr announces, divided by the cores.
COMPILE_SECONDS = {"checks": 20.0, "distances": 5.0, "sdqm": 22.0, "lbw": 25.0, "parallel": 25.0}

#: Groups a plan needs compiled before it starts (no numpy twin), and those that compile in
#: the background while the numpy paths serve.
FOREGROUND, BACKGROUND = ("checks", "distances"), ("sdqm", "lbw", "parallel")

_PACKAGE = Path(__file__).resolve().parent
_WARMING = {"until": None, "checked": 0.0}


def kernel_mode():
    """``GRASPOPT_KERNELS``: ``"auto"`` (default), ``"1"`` (compile in this process) or ``"0"`` (off)."""
    mode = os.environ.get("GRASPOPT_KERNELS", "auto").strip().lower() or "auto"
    return mode if mode in ("0", "1") else "auto"


def kernel_stamp():
    """(stamp file, hash of the kernel sources): numba's cache of them is warm when they match.

    The stamp lies where numba caches the kernels: ``NUMBA_CACHE_DIR`` when set, else the
    package's ``__pycache__``.

    Returns
    -------
    stamp : Path
    digest : str
    """
    digest = hashlib.blake2b(b"".join((_PACKAGE / name).read_bytes() for name in KERNEL_SOURCES)).hexdigest()
    cache = Path(os.environ["NUMBA_CACHE_DIR"]) if os.environ.get("NUMBA_CACHE_DIR") else _PACKAGE / "__pycache__"
    return cache / "graspopt-kernels.stamp", digest


def kernels_warm():
    """True when every kernel is in numba's cache for the present sources."""
    stamp, digest = kernel_stamp()
    try:
        return stamp.read_text() == digest
    except OSError:
        return False


def write_stamp():
    """Record that every kernel compiled for the present sources."""
    stamp, digest = kernel_stamp()
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text(digest)


def compile_groups(groups, nice=0):
    """Start one ``python -m graspopt._warmup GROUP`` process per group.

    Parameters
    ----------
    groups : sequence of str
        Names of :data:`COMPILE_SECONDS`.
    nice : int
        Niceness added to the processes (POSIX).

    Returns
    -------
    processes : list of subprocess.Popen
    """
    env = dict(os.environ, GRASPOPT_KERNELS="1")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (str(_PACKAGE.parent), env.get("PYTHONPATH"))))
    setup = (lambda: os.nice(nice)) if nice and hasattr(os, "nice") else None
    return [subprocess.Popen([sys.executable, "-m", "graspopt._warmup", group], env=env, preexec_fn=setup,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for group in groups]


def _wait(processes, groups):
    failed = []
    for group, process in zip(groups, processes):
        _, error = process.communicate()
        if process.returncode != 0:
            failed.append(f"{group}: {error.decode(errors='replace').strip().splitlines()[-1:] or ['no message']}")
    if failed:
        raise RuntimeError("the numba kernels did not compile (" + "; ".join(failed) + ")")


def _estimate(groups, processes):
    cpu = [COMPILE_SECONDS[g] for g in groups]
    return max(max(cpu), sum(cpu) / max(1, min(processes, os.cpu_count() or 1)))


def warm_up(echo=print):
    """Compile every kernel now, in parallel processes, and write the stamp (``graspopt warmup``).

    Parameters
    ----------
    echo : callable
        Where the notice goes.

    Returns
    -------
    seconds : float
        Wall time taken (0 when the cache was warm).
    """
    if kernels_warm():
        return 0.0
    seconds = _estimate(FOREGROUND, len(FOREGROUND)) + _estimate(BACKGROUND, len(BACKGROUND))
    echo(f"graspopt: compiling the SDQM kernels once, ~{seconds:.0f} s (numba; later runs load them from its cache)")
    start = time.perf_counter()
    # the clamp checks' kernels first: the background groups call them too and then load them
    # from the cache (all five at once compiled the shared ones in several processes: 143 s of
    # CPU in all, measured on a loaded machine)
    _wait(compile_groups(FOREGROUND), FOREGROUND)
    _wait(compile_groups(BACKGROUND), BACKGROUND)
    write_stamp()
    return time.perf_counter() - start


def _lock():
    """The background compile's lock file, or None when another process holds a fresh one."""
    stamp, _ = kernel_stamp()
    lock = stamp.with_name("graspopt-kernels.compiling")
    try:
        if lock.is_file() and time.time() - lock.stat().st_mtime < 600:
            return None
        lock.parent.mkdir(parents=True, exist_ok=True)
        lock.write_text(str(os.getpid()))
        return lock
    except OSError:
        return None


def prepare_kernels(echo=None):
    """Make the kernels a run needs ready; start the rest in the background (cold cache only).

    Does nothing when the cache is warm or ``GRASPOPT_KERNELS`` is ``0`` or ``1``. Otherwise
    it compiles the clamp checks' kernels in parallel processes (waiting for them, with a
    line on ``echo`` first), then starts one detached low-priority process that compiles the
    SDQM and LBW kernels and writes the stamp; until then :func:`numpy_until_warm` is True in
    this process.

    Parameters
    ----------
    echo : callable, optional
        Where the notice goes (default: a line on stderr).

    Returns
    -------
    seconds : float
        Wall time spent waiting for the compile.
    """
    if kernel_mode() != "auto" or _WARMING["until"] is not None or kernels_warm():
        return 0.0
    if echo is None:
        def echo(line):
            print(line, file=sys.stderr, flush=True)
    _WARMING["until"] = "stamp"
    lock = _lock()
    start = time.perf_counter()
    if lock is not None:
        echo(f"graspopt: compiling the SDQM kernels once, ~{_estimate(FOREGROUND, len(FOREGROUND)):.0f} s now and "
             f"~{_estimate(BACKGROUND, 1):.0f} s more in the background (numba; this run uses the numpy paths of "
             "SDQM and LBW meanwhile; `graspopt warmup` does it all up front)")
        _wait(compile_groups(FOREGROUND), FOREGROUND)
        echo(f"graspopt: compiled the kernels this run needs in {time.perf_counter() - start:.0f} s")
        env = dict(os.environ, GRASPOPT_KERNELS="1")
        env["PYTHONPATH"] = os.pathsep.join(filter(None, (str(_PACKAGE.parent), env.get("PYTHONPATH"))))
        subprocess.Popen([sys.executable, "-m", "graspopt._warmup", "--background", str(lock)], env=env,
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    return time.perf_counter() - start


def numpy_until_warm():
    """True while a background compile started by :func:`prepare_kernels` has not finished.

    Looks at the stamp at most once a second; once it is there the compiled kernels serve.
    """
    if _WARMING["until"] is None:
        return False
    now = time.monotonic()
    if now - _WARMING["checked"] < 1.0:
        return True
    _WARMING["checked"] = now
    if kernels_warm():
        _WARMING["until"] = None
        return False
    return True
