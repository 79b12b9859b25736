import json
import os
import signal
import stat
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from graspopt import _files
from graspopt._checks import GraspoptError

from fuzz import FUZZ_EXAMPLES


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# -- writing: never harm ------------------------------------------------------------------


def test_write_atomic_writes_text_and_bytes(tmp_path):
    _files.write_atomic(tmp_path / "a.json", '{"x": 1}')
    _files.write_atomic(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "a.json").read_text() == '{"x": 1}'
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert leftovers(tmp_path) == []


def test_devices_are_refused_and_left_alone():
    before = os.stat("/dev/null")
    with pytest.raises(GraspoptError, match="/dev/null.*character device.*regular file"):
        _files.write_atomic("/dev/null", "{}")
    with pytest.raises(GraspoptError, match="character device"):
        _files.check_outputs({"--out": "/dev/null"})
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_fifo_is_refused(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(GraspoptError, match="FIFO"):
        _files.write_atomic(fifo, "{}")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert leftovers(tmp_path) == []


def test_directory_is_refused(tmp_path):
    with pytest.raises(GraspoptError, match="--figure.*directory"):
        _files.check_outputs({"--figure": tmp_path})
    with pytest.raises(GraspoptError, match="directory"):
        _files.write_atomic(tmp_path, "x")
    assert tmp_path.is_dir()


def test_symlinks_are_written_through(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    _files.write_atomic(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text() == "new"
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to(tmp_path / "created.json")
    _files.write_atomic(dangling, "made")
    assert dangling.is_symlink() and (tmp_path / "created.json").read_text() == "made"


def test_symlink_to_a_device_is_refused(tmp_path):
    link = tmp_path / "out.json"
    link.symlink_to("/dev/null")
    with pytest.raises(GraspoptError, match="character device"):
        _files.write_atomic(link, "x")
    assert link.is_symlink()


def test_an_input_is_never_an_output(tmp_path):
    mesh = tmp_path / "part.stl"
    mesh.write_bytes(b"solid x\nendsolid x\n")
    with pytest.raises(GraspoptError, match="--out.*is the input.*part.stl"):
        _files.check_outputs({"--out": mesh}, inputs=[mesh])
    # the same file by another spelling or through a link
    link = tmp_path / "alias.stl"
    link.symlink_to(mesh)
    with pytest.raises(GraspoptError, match="is the input"):
        _files.check_outputs({"--out": tmp_path / "." / "part.stl"}, inputs=[link])
    with pytest.raises(GraspoptError, match="is the input"):
        _files.write_atomic(link, "{}", inputs=[mesh])
    assert mesh.read_bytes() == b"solid x\nendsolid x\n"


def test_two_outputs_never_share_a_file(tmp_path):
    with pytest.raises(GraspoptError, match="--figure.*also the output of --out"):
        _files.check_outputs({"--out": tmp_path / "x", "--figure": tmp_path / "x", "--scene": None})
    assert _files.check_outputs({"--out": tmp_path / "x", "--figure": tmp_path / "y"}) == {
        "--out": tmp_path / "x",
        "--figure": tmp_path / "y",
    }


def test_missing_and_unwritable_folders_are_named_before_any_work(tmp_path, monkeypatch):
    with pytest.raises(GraspoptError, match="--out.*folder.*does not exist"):
        _files.check_outputs({"--out": tmp_path / "nope" / "x.json"})
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    # root may write anywhere, so the refusal of a read-only folder is tested through os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(locked) else real_access(p, mode))
    with pytest.raises(GraspoptError, match=r"--out '.*locked/x.json': the folder .*locked' is not writable"):
        _files.check_outputs({"--out": locked / "x.json"})


def test_mode_of_an_existing_file_is_kept(tmp_path):
    path = tmp_path / "secret.json"
    path.write_text("old")
    path.chmod(0o600)
    _files.write_atomic(path, "new")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600 and path.read_text() == "new"
    fresh = tmp_path / "fresh.json"
    umask = os.umask(0o022)
    try:
        _files.write_atomic(fresh, "x")
    finally:
        os.umask(umask)
    assert stat.S_IMODE(os.stat(fresh).st_mode) == 0o644


def test_fsync_before_rename(tmp_path, monkeypatch):
    calls = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (calls.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace", lambda a, b: (calls.append("replace"), real_replace(a, b))[1])
    _files.write_atomic(tmp_path / "x", "data")
    assert calls[:2] == ["fsync", "replace"]


def test_failure_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "x.json"
    path.write_text("old")

    def broken(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", broken)
    with pytest.raises(GraspoptError, match="x.json.*the disk is full .No space left on device.*nothing was written"):
        _files.write_atomic(path, "new")
    assert path.read_text() == "old" and leftovers(tmp_path) == []


def test_write_all_is_all_or_nothing(tmp_path):
    first = tmp_path / "a.json"
    first.write_text("old")
    with pytest.raises(TypeError):
        _files.write_all({first: "new", tmp_path / "b.png": 12345})  # not str or bytes
    assert first.read_text() == "old" and not (tmp_path / "b.png").exists() and leftovers(tmp_path) == []
    _files.write_all({"--out": (first, "new"), "--figure": (tmp_path / "b.png", b"png")})
    assert first.read_text() == "new" and (tmp_path / "b.png").read_bytes() == b"png"


def test_temporaries_of_a_killed_writer_are_removed_by_the_next_write(tmp_path):
    target = tmp_path / "plan.json"
    code = (
        "import os, sys; sys.path.insert(0, %r)\n"
        "from graspopt import _files\n"
        "os.fsync = lambda fd: os.kill(os.getpid(), 9)\n"  # die mid-write, after the data
        "_files.write_atomic(%r, 'x' * 1000)\n"
    ) % (os.path.dirname(os.path.dirname(os.path.abspath(_files.__file__))), str(target))
    process = subprocess.run([sys.executable, "-c", code])
    assert process.returncode == -signal.SIGKILL
    assert len(leftovers(tmp_path)) == 1 and not target.exists()
    unrelated = tmp_path / ".other.json.1.abc.tmp"
    unrelated.write_text("not ours")
    _files.write_atomic(target, "done")
    assert target.read_text() == "done"
    assert leftovers(tmp_path) == [unrelated.name]


# -- reading: never crash -----------------------------------------------------------------


def test_read_json_names_the_file_for_every_failure(tmp_path):
    path = tmp_path / "plan.json"
    cases = {
        b"[" * 5000 + b"]" * 5000: "nested deeper than 64",
        b'{"a": ' * 100 + b"1" + b"}" * 100: "nested deeper than 64",
        b'{"x": 1e400}': "beyond the float range",
        b'{"x": NaN}': "not a finite number",
        b'{"x": ' + b"9" * 400 + b"}": "too large",
        b'{"x": ' + b"9" * 5000 + b"}": "bad number",
        b'{"x": "\xff\xfe"}': "not UTF-8.*0xff.*save the file as UTF-8",
        b'{"x": ': "not valid JSON",
        b"": "not valid JSON",
    }
    for content, message in cases.items():
        path.write_bytes(content)
        with pytest.raises(GraspoptError, match=f"plan.json: .*{message}"):
            _files.read_json(path)
    path.write_bytes(b'{"note": "' + b"[" * 100 + b'"}')  # brackets inside a string are text
    assert _files.read_json(path) == {"note": "[" * 100}
    path.write_bytes(b"[1, 2]")
    with pytest.raises(GraspoptError, match="plan.json: expected a JSON object, got array"):
        _files.read_json(path, expect=dict)
    with pytest.raises(GraspoptError, match="missing.json: no such file"):
        _files.read_json(tmp_path / "missing.json")
    with pytest.raises(GraspoptError, match="is a directory, not a file to read"):
        _files.read_json(tmp_path)


def test_read_toml_names_the_file_for_every_failure(tmp_path):
    path = tmp_path / "p.toml"
    cases = {
        b"a = " + b"[" * 5000 + b"]" * 5000: "nested deeper",
        b"a = " + b"[" * 70 + b"]" * 70: "nested deeper than 64",
        b"a = " + b"9" * 400: "too large",
        b'a = "\xe9t\xe9"': "not UTF-8",
        b"a = = 1": "invalid TOML",
    }
    for content, message in cases.items():
        path.write_bytes(content)
        with pytest.raises(GraspoptError, match=f"p.toml: .*{message}"):
            _files.read_toml(path)
    path.write_bytes(b"a = 1\n[b]\nc = 'x'\n")
    assert _files.read_toml(path) == {"a": 1, "b": {"c": "x"}}


def test_field_and_reading_name_the_file_and_key():
    data = {"part": [], "qualities": "x", "mu": True, "n": 3}
    with pytest.raises(GraspoptError, match="plan.json: 'part' must be a object, got array"):
        _files.field(data, "part", dict, "plan.json")
    with pytest.raises(GraspoptError, match="'mu' must be a number, got boolean"):
        _files.field(data, "mu", float, "plan.json")
    with pytest.raises(GraspoptError, match="plan.json: missing 'grasp'"):
        _files.field(data, "grasp", dict, "plan.json")
    assert _files.field(data, "n", float, "plan.json") == 3
    assert _files.field(data, "grasp", dict, "plan.json", required=False, default={}) == {}
    with pytest.raises(GraspoptError, match=r"plan.json: malformed data \(AttributeError"):
        with _files.reading("plan.json"):
            data["part"].get("name")
    with pytest.raises(GraspoptError, match="plan.json: missing 'forces'"):
        with _files.reading("plan.json"):
            data["forces"]
    class Special(GraspoptError):
        pass

    with pytest.raises(Special, match="^points: bad$"):
        with _files.reading("plan.json"):
            raise Special("points: bad")


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False) | st.integers() | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=4), children, max_size=4),
    max_leaves=20,
)


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=st.binary(max_size=300) | json_values.map(lambda v: json.dumps(v).encode()))
def test_fuzz_read_json_raises_only_graspopt_errors(tmp_path, content):
    path = tmp_path / "fuzz.json"
    path.write_bytes(content)
    try:
        _files.read_json(path)
    except GraspoptError as error:
        assert str(error).startswith(str(path))


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(content=st.binary(max_size=300) | st.text(alphabet='[]{}=",.ab1eE+-\n ', max_size=200).map(str.encode))
def test_fuzz_read_toml_raises_only_graspopt_errors(content, tmp_path_factory):
    path = tmp_path_factory.mktemp("toml") / "fuzz.toml"
    path.write_bytes(content)
    try:
        _files.read_toml(path)
    except GraspoptError as error:
        assert str(error).startswith(str(path))


def test_a_full_disk_is_named_and_leaves_the_old_file(tmp_path, monkeypatch):
    """A full disk was a bare OSError (issue 32): simulated by an fsync that fails with ENOSPC."""
    import errno

    from graspopt._files import write_all

    target = tmp_path / "plan.json"
    target.write_text("old")

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(GraspoptError, match=r"--out '.*plan.json': the disk is full \(No space left on device\)"):
        write_all({"--out": (target, "new" * 1000)})
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_writing_to_dev_full_is_refused_before_any_work(tmp_path):
    from graspopt._files import check_outputs

    with pytest.raises(GraspoptError, match="'/dev/full': is a character device"):
        check_outputs({"--out": "/dev/full"})


def test_a_file_without_write_bits_is_read_only_even_for_root(tmp_path):
    """As root, os.access says every file is writable: read-only outputs were overwritten (issue 32)."""
    from graspopt._files import check_outputs, write_atomic

    target = tmp_path / "kept.html"
    target.write_text("old")
    target.chmod(0o444)
    with pytest.raises(GraspoptError, match="read-only"):
        check_outputs({"--out": target})
    with pytest.raises(GraspoptError, match="read-only"):
        write_atomic(target, "new")
    assert target.read_text() == "old"
