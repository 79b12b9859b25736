"""Progress of the stages that can take seconds, on stderr, in the user's words (private).

:func:`progress` is a tqdm bar (stderr, off when ``enabled`` is False: ``--quiet``,
``plan(progress=False)``); :func:`stage` announces a stage and, when it took over
``report_after`` seconds, how long. The planner passes its ``progress`` flag as ``enabled``::

    with stage("stress and sag (shell model)", enabled=progress_flag):
        result = stress(part, grasp)
    for k in progress(range(rounds), desc="layout search rounds", enabled=progress_flag):
        ...

Examples
--------
>>> from graspopt._progress import progress, stage
>>> with stage("nothing", enabled=False):
...     sum(progress(range(3), desc="counting", enabled=False))
3
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

__all__ = ["progress", "stage", "say"]


def say(message, enabled=True):
    """One line ``graspopt: message`` on stderr."""
    if enabled:
        print(f"graspopt: {message}", file=sys.stderr, flush=True)


def progress(iterable=None, total=None, desc="", unit="it", enabled=True):
    """A tqdm progress bar on stderr over ``iterable`` (or updated by hand up to ``total``).

    Parameters
    ----------
    iterable : iterable, optional
    total : int, optional
    desc : str
        What is being done, in the user's words ("FEM solves", "layout search rounds").
    unit : str
    enabled : bool
        False draws nothing (the iterable is still iterated).

    Returns
    -------
    bar : tqdm.tqdm
    """
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=f"graspopt: {desc}" if desc else "graspopt", unit=unit,
                disable=not enabled, file=sys.stderr, leave=False, mininterval=0.5)


@contextmanager
def stage(description, enabled=True, report_after=1.0):
    """Announce a stage on stderr; when it took over ``report_after`` seconds, say how long."""
    say(f"{description}...", enabled)
    start = time.perf_counter()
    yield
    seconds = time.perf_counter() - start
    if seconds > report_after:
        say(f"{description}: {seconds:.1f} s", enabled)
