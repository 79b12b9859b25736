"""Tests of graspopt._compile: when the numba kernels compile, and what a run uses meanwhile."""

import numpy as np

import graspopt as go
from graspopt import _compile, quality


def test_the_stamp_says_warm_only_for_the_present_sources(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    stamp, digest = _compile.kernel_stamp()
    assert stamp.parent == tmp_path and not _compile.kernels_warm()
    stamp.write_text("an older digest")
    assert not _compile.kernels_warm()  # edited kernels: numba's stale index files are not a warm cache
    _compile.write_stamp()
    assert stamp.read_text() == digest and _compile.kernels_warm()


def test_kernel_mode_reads_the_environment(monkeypatch):
    for value, mode in (("0", "0"), ("1", "1"), ("auto", "auto"), ("", "auto"), ("yes", "auto")):
        monkeypatch.setenv("GRASPOPT_KERNELS", value)
        assert _compile.kernel_mode() == mode


def test_nothing_compiles_in_the_background_unless_auto(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # cold
    monkeypatch.setenv("GRASPOPT_KERNELS", "1")
    lines = []
    assert _compile.prepare_kernels(echo=lines.append) == 0.0 and lines == []
    assert not _compile.numpy_until_warm() and not (tmp_path / "graspopt-kernels.compiling").exists()


def test_while_the_kernels_compile_the_numpy_paths_give_the_same_values(monkeypatch, tmp_path):
    rng = np.random.default_rng(0)
    points = rng.random((50, 4, 3))
    lengths = np.array([1.0, 0.6, 0.2])
    compiled = go.sdqm(points, lengths)
    assert quality.compiled_kernels() is not None
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # no stamp there: still compiling
    monkeypatch.setitem(_compile._WARMING, "until", "stamp")
    monkeypatch.setitem(_compile._WARMING, "checked", 0.0)
    assert _compile.numpy_until_warm() and quality.compiled_kernels() is None
    assert np.allclose(go.sdqm(points, lengths), compiled, rtol=1e-9, atol=0)
    _compile.write_stamp()  # the background compile is done
    monkeypatch.setitem(_compile._WARMING, "checked", 0.0)
    assert not _compile.numpy_until_warm() and quality.compiled_kernels() is not None
