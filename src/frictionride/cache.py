"""The disk cache of what is slow to make and fixed by its inputs: the sampled Green's
functions, the tail's exponential fits, the filter designs. joblib memorizes each function
under :func:`cache_dir`, in a subfolder named for the arithmetic of this installation
(:func:`frictionride.arithmetic.cache_tag`). Kept below every module that caches, so that none
imports another for its cache.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

from . import arithmetic

#: joblib's advice that writing a call's metadata into the cache took over half a second
#: (a busy disk): its results are the same, so it is not passed on to the user
JOBLIB_SLOW_STORE = "Persisting input arguments took"
warnings.filterwarnings("ignore", message=JOBLIB_SLOW_STORE, category=UserWarning)


def cache_dir() -> Path:
    """``$FRICTIONRIDE_CACHE_DIR``, else ``$XDG_CACHE_HOME/frictionride``, else
    ``~/.cache/frictionride``."""
    explicit = os.environ.get("FRICTIONRIDE_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "frictionride"


_memorized: dict = {}


def cached_function(fn, folder: Path | None = None):
    """``fn`` memorized by joblib under ``folder`` (default :func:`cache_dir`), or None if the
    folder cannot be written (then the caller computes without a cache). The entries live in
    a subfolder named by :func:`frictionride.arithmetic.cache_tag`: another library version
    or compilation contract misses them (joblib's own key is the function's code and its
    arguments, algorithm versions included)."""
    folder = (cache_dir() if folder is None else Path(folder)) / arithmetic.cache_tag()
    key = (str(folder), fn.__module__, fn.__qualname__)
    if key in _memorized:
        return _memorized[key]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return None  # not cached this time; checked again on the next call
    import joblib

    func = joblib.Memory(location=str(folder), verbose=0).cache(fn)
    _memorized[key] = func
    return func


def call_cached(fn, args, use_cache: bool, computations):
    """``(fn(*args), cache_hit)``: through the disk cache under :func:`cache_dir` when
    ``use_cache``, else (or where the cache is unusable, went away or filled the disk)
    computed directly. ``computations()`` reads the caller's count of ``fn``'s runs, which
    tells a hit from a miss."""
    if use_cache:
        func = cached_function(fn, cache_dir())
        if func is not None:
            before = computations()
            try:
                result = func(*args)
            except OSError:
                pass  # the cache went away or filled the disk: compute without it
            else:
                return result, computations() == before
    return fn(*args), False
