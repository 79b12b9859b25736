import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# The same examples on every run, so that CI is reproducible; GRASPOPT_HYPOTHESIS=random draws new
# ones (for a local hunt, with GRASPOPT_FUZZ_EXAMPLES for the file fuzzers' size).
settings.register_profile("reproducible", derandomize=True)
settings.register_profile("random", derandomize=False)
settings.load_profile("random" if os.environ.get("GRASPOPT_HYPOTHESIS") == "random" else "reproducible")

#: The real CAD exports of ../shared/realparts (CI lays shared/ beside the clone).
REALPARTS = Path(os.environ.get("GRASPOPT_REALPARTS", Path(__file__).parents[2] / "shared" / "realparts"))


@pytest.fixture
def realparts():
    if not (REALPARTS / "SOURCES.md").is_file():
        pytest.fail(f"real CAD parts not found at {REALPARTS} (set GRASPOPT_REALPARTS or put shared/ beside the repo)")
    return REALPARTS


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


#: The modules with numba kernels (``cache=True``), relative to the package.
KERNEL_SOURCES = ("_sdqm_core.py", "_kernels.py", "_search_kernels.py", "_distances.py", "_wrench_depth.py",
                  "constraints/_proofs.py")


def _kernel_stamp():
    """(stamp file, hash of the kernel sources): numba's cache of them is warm when they match."""
    import hashlib
    import importlib.util

    package = Path(importlib.util.find_spec("graspopt").origin).parent
    digest = hashlib.blake2b(b"".join((package / name).read_bytes() for name in KERNEL_SOURCES)).hexdigest()
    cache = Path(os.environ["NUMBA_CACHE_DIR"]) if os.environ.get("NUMBA_CACHE_DIR") else package / "__pycache__"
    return cache / "graspopt-kernels.stamp", digest


def pytest_configure(config):
    """With several xdist workers and a cold numba cache, compile the kernels once first.

    Otherwise every worker compiles the same kernels at once (see ``tests/kernel_warmup.py``).
    """
    import subprocess
    import sys

    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return  # an xdist worker, or one process: kernels compile on first use
    if os.environ.get("GRASPOPT_KERNELS", "1") == "0":
        return
    stamp, digest = _kernel_stamp()
    if stamp.is_file() and stamp.read_text() == digest:
        return  # compiled for these sources already
    from kernel_warmup import GROUPS

    script = Path(__file__).with_name("kernel_warmup.py")
    processes = [subprocess.Popen([sys.executable, str(script), str(group)]) for group in range(GROUPS)]
    failed = [group for group, process in enumerate(processes) if process.wait() != 0]
    if failed:
        raise pytest.UsageError(f"tests/kernel_warmup.py failed for group(s) {failed}: the numba kernels do not compile")
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text(digest)
