"""The generated corpus of bad inputs (``tests/fuzz.py``) through the command line (issue 32).

Each case runs ``graspopt.cli.main`` in this process on files written for it and is classed:
``ok`` (the expected class of outcome), ``traceback`` (an exception left ``main``), ``hang``
(longer than ``CASE_TIMEOUT``), ``silent wrong`` (an expected refusal that exited 0 or 1),
``misleading`` (a refusal whose message lacks a name it must hold, or a refusal of a valid
input). A crash (segfault) kills the test run itself. CI runs ``FUZZ_EXAMPLES`` cases (about
100, under a minute); ``GRASPOPT_FUZZ_EXAMPLES=2000`` is the full size.
"""

import collections
import contextlib
import io
import json
import os
import signal
import stat
import traceback

import pytest

from fuzz import CASE_TIMEOUT, FUZZ_EXAMPLES, PLAN_ARGS, corpus
from graspopt.cli import main


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


def _write(folder, files):
    for name, content in files.items():
        path = folder / name
        if content is None:
            path.mkdir()
        elif content == "fifo":
            os.mkfifo(path)
        elif content == "readonly":
            path.write_text("old")
            path.chmod(stat.S_IRUSR | stat.S_IRGRP)
        else:
            path.write_bytes(content)


def run_case(case, folder):
    """(class, exit code, stderr) of one case."""
    _write(folder, case.files)
    argv = [a.replace("{dir}", str(folder)) for a in case.argv]
    names = [n.replace("{dir}", str(folder)) for n in case.names]
    stderr = io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_TIMEOUT)
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exit_:  # argparse's usage errors
                code = exit_.code if isinstance(exit_.code, int) else 2
    except _Hang:
        return "hang", None, ""
    except Exception:  # noqa: BLE001  (what the corpus hunts)
        return "traceback", None, traceback.format_exc()
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    message = stderr.getvalue()
    if code == 2:
        missing = [n for n in names if n not in message]
        if case.expect == "result":
            return "misleading", code, message
        return ("misleading" if missing else "ok"), code, message
    if code in (0, 1):
        return ("silent wrong" if case.expect == "error" else "ok"), code, message
    return "traceback", code, message  # 3 (an internal error) or anything else


@pytest.fixture(scope="module")
def plan_json(tmp_path_factory):
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    assert main([*PLAN_ARGS, "--out", str(path)]) in (0, 1)
    return json.loads(path.read_text())


def test_fuzz_corpus_of_bad_inputs_gives_only_results_and_clean_errors(plan_json, tmp_path):
    cases = corpus(FUZZ_EXAMPLES, plan_json)
    outcomes = collections.Counter()
    bad = []
    for k, case in enumerate(cases):
        folder = tmp_path / f"case{k}"
        folder.mkdir()
        kind, code, message = run_case(case, folder)
        outcomes[kind] += 1
        if kind != "ok":
            bad.append((case.family, case.label, kind, code, message[-600:]))
    families = collections.Counter(case.family for case in cases)
    print(f"\n{len(cases)} cases {dict(families)}: {dict(outcomes)}")
    for entry in bad:
        print(*entry[:4], entry[4].strip().splitlines()[-1:] if entry[4].strip() else "")
    assert bad == []


def test_the_corpus_holds_every_family_and_grows_with_the_size(plan_json):
    small, large = corpus(10, plan_json), corpus(400, plan_json)
    assert {c.family for c in small} == {"mesh", "toml", "json", "plan json", "output"}
    assert len(large) == 400 > len(small)
    assert [c.label for c in large] == [c.label for c in corpus(400, plan_json)]  # seeded
    # every fixed refusal names the file or option and, for TOMLs, the key
    for case in small:
        if case.expect == "error":
            assert case.names, case.label
