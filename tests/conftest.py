"""Test configuration shared by every folder of tests/ (which mirrors the package's layout).

pytest imports test modules by their file name with their folder on ``sys.path`` (the default
"prepend" import mode; file names are unique across folders). Some test modules reuse another
one's scene builders or comparison helpers (``from test_reliability import _compare_runs``), and
all use ``from helpers import ...``: every test folder is put on ``sys.path`` here, once, so
those imports do not depend on the order in which pytest collects the folders.
"""

import sys
from pathlib import Path

_TESTS = Path(__file__).resolve().parent
for _folder in sorted({p.parent for p in _TESTS.rglob("test_*.py")} | {_TESTS}):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))
