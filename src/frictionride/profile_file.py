"""Reading a measured profile from a file: the room beside :mod:`frictionride.irregularity`
that does the file's input, so that the numerical modules never import pandas or pyarrow."""

from __future__ import annotations

import os

from .errors import ProfileError
from .irregularity import Profile, check_profile_request, profile_from_columns

__all__ = ["read_profile"]


def read_profile(path, length_m, *, lead_in_m=None, reach_m=None) -> Profile:
    """Measured profile from a CSV (.csv) or Parquet (.parquet, .pq) file with columns
    ``x_m`` and ``r_m``: read here, checked and interpolated by
    :func:`frictionride.irregularity.profile_from_columns` (which says what the columns must
    hold). Raises ProfileError (key irregularity.profile_path, value the path) saying what is
    wrong."""
    path_str = os.fspath(path)

    def fail(reason: str):
        raise ProfileError("irregularity.profile_path", path_str, reason)

    check_profile_request(length_m, lead_in_m, reach_m)
    ext = os.path.splitext(path_str)[1].lower()
    if ext not in (".csv", ".parquet", ".pq"):
        fail(f"unsupported extension {ext!r}; use .csv, .parquet or .pq")
    if not os.path.exists(path_str):
        fail("file does not exist")
    if not os.path.isfile(path_str):
        fail("not a regular file")

    import pandas as pd

    try:
        if ext == ".csv":
            frame = pd.read_csv(path_str)
        else:
            frame = pd.read_parquet(path_str, engine="pyarrow")
    except Exception as exc:  # any reader failure means the same thing to the user
        fail(f"cannot be read as {ext[1:]}: {type(exc).__name__}: {exc}")

    missing = [name for name in ("x_m", "r_m") if name not in frame.columns]
    if missing:
        fail(f"missing column(s) {missing}; found {list(map(str, frame.columns))}")
    columns = {}
    for name in ("x_m", "r_m"):
        try:
            columns[name] = pd.to_numeric(frame[name], errors="raise").to_numpy(dtype=float)
        except (ValueError, TypeError) as exc:
            fail(f"column {name!r} is not numeric: {exc}")
    return profile_from_columns(
        columns["x_m"], columns["r_m"], path_str, length_m, lead_in_m=lead_in_m, reach_m=reach_m
    )
