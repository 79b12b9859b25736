"""Sizes of the hypothesis fuzz tests: small in CI, larger with GRASPOPT_FUZZ_EXAMPLES.

CI runs every fuzz test with ``FUZZ_EXAMPLES`` (default 100) examples, all of them together in
well under a minute; ``GRASPOPT_FUZZ_EXAMPLES=2000 pytest tests -k fuzz`` is the local run.
"""

import os

FUZZ_EXAMPLES = int(os.environ.get("GRASPOPT_FUZZ_EXAMPLES", "100"))
