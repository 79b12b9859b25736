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


# Kernels compile in the process that uses them (the tests of the compiled kernels need them
# compiled, not the numpy paths a first run on a cold cache uses meanwhile: graspopt._compile).
os.environ.setdefault("GRASPOPT_KERNELS", "1")


def pytest_configure(config):
    """With several xdist workers and a cold numba cache, compile the kernels once first.

    Otherwise every worker compiles the same kernels at once; ``graspopt._compile.warm_up``
    compiles disjoint groups in parallel processes (``graspopt._warmup``), each kernel once, and
    the workers then load them from numba's cache.
    """
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return  # an xdist worker, or one process: kernels compile on first use
    if os.environ.get("GRASPOPT_KERNELS") == "0":
        return
    from graspopt._compile import warm_up

    try:
        warm_up(echo=lambda line: print(line, flush=True))
    except RuntimeError as error:
        raise pytest.UsageError(f"{error}: the numba kernels do not compile") from error
