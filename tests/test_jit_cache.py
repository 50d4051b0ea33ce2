"""Pruning of old compiled-kernel cache folders (rockdem/_jit_cache.py)."""

from __future__ import annotations

import os
import time

from rockdem._jit_cache import prune_jit_caches


def test_prune_keeps_current_recent_and_newest_folders(tmp_path):
    now = time.time()
    current = tmp_path / "numba-current"
    current.mkdir()
    ages = {"new0": 10.0, "new1": 20.0, "old0": 3 * 86400.0, "old1": 4 * 86400.0}
    for name, age in ages.items():
        p = tmp_path / f"numba-{name}"
        p.mkdir()
        (p / "x.nbi").write_text("x")
        os.utime(p, (now - age, now - age))
    (tmp_path / "other").mkdir()  # not a cache folder: never touched
    os.utime(current, (now - 10 * 86400.0, now - 10 * 86400.0))  # current: kept whatever age
    prune_jit_caches(current, keep=1, min_age_s=86400.0)
    left = sorted(p.name for p in tmp_path.iterdir())
    # new0 is the newest kept; new1 is younger than a day; old0/old1 are beyond keep and old.
    assert left == ["numba-current", "numba-new0", "numba-new1", "other"]
