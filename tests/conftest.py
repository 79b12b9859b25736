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
