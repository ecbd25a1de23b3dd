"""The cold start: a fresh process with empty caches against a warm one."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def cold_warm():
    """Wall time of `frictionride simulate` (paper preset) with empty numba and Green's
    function caches, then again."""
    exe = [sys.executable, "-m", "frictionride.cli", "simulate", "--preset", "paper"]
    with tempfile.TemporaryDirectory() as d:
        env = {
            **os.environ,
            "NUMBA_CACHE_DIR": str(Path(d) / "numba"),
            "FRICTIONRIDE_CACHE_DIR": str(Path(d) / "fr"),
        }
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run(exe, env=env, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    return {"cold_s": times[0], "warm_s": times[1]}
