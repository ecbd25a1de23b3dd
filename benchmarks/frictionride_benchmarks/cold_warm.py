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


def vehicle_compile(quick=False):
    """Wall time of `frictionride simulate` for the bogie and then the wagon (5 m each), in
    fresh processes sharing one empty numba cache: the bogie's run compiles the vehicle
    kernel for its shape and what every shape shares, the wagon's compiles its own shape;
    then each again, loaded from the cache. ``quick`` changes nothing (the compilation is
    the measurement)."""
    with tempfile.TemporaryDirectory() as d:
        env = {
            **os.environ,
            "NUMBA_CACHE_DIR": str(Path(d) / "numba"),
            "FRICTIONRIDE_CACHE_DIR": str(Path(d) / "fr"),
        }
        out = {}
        for when in ("cold", "warm"):
            for preset in ("bogie", "wagon"):
                exe = [sys.executable, "-m", "frictionride.cli", "simulate", "--preset", preset]
                exe += ["--set", "run.distance_m=5", "--out", str(Path(d) / f"{preset}.parquet")]
                t0 = time.perf_counter()
                subprocess.run(exe, env=env, check=True, capture_output=True)
                out[f"{preset}_{when}_s"] = time.perf_counter() - t0
    return out
