"""Parquet output: atomic writes, parameters and summaries in the schema metadata."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import pyarrow as pa
import pyarrow.parquet as pq

#: Schema metadata key under which frictionride stores its JSON document.
METADATA_KEY = b"frictionride"


def _json_default(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _finite_or_null(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_null(v) for v in obj]
    return obj


def to_json(obj: Any) -> str:
    """Strict JSON (NaN and infinity become null), keys sorted."""
    return json.dumps(_finite_or_null(obj), default=_json_default, sort_keys=True, allow_nan=False)


def _read_umask() -> int:
    # os.umask can only be read by setting it: do it once, not around every write (a
    # moment of umask 0 would leak into files other threads create meanwhile)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def check_creatable(path: str | os.PathLike, key: str) -> None:
    """Refuse (ParameterError naming ``key``) a file or folder ``path`` that cannot be
    written: the nearest of its parents that exists is a file, or is not writable (a folder
    that exists already is written into, not beside). Nothing is created."""
    from .errors import ParameterError

    path = Path(path)
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParameterError(key, str(path), f"cannot be written: {parent} is a file")
            if not path.is_dir() and not os.access(parent, os.W_OK | os.X_OK):
                raise ParameterError(key, str(path), f"cannot be written: {parent} is not writable")
            return


def write_atomically(path: str | os.PathLike, write) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it to ``path``:
    a reader never sees a partial file, and an interrupted write leaves only a hidden
    temporary (dot-prefixed, so Parquet datasets skip it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        # mkstemp makes the file private (0600); give it the mode any new file would get
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


class DamagedFileError(OSError):
    """A Parquet file that cannot be read, or whose content is not what it recorded."""


def content_digest(table: pa.Table) -> str:
    """SHA-256 of a table's columns (names, types and values), independent of how Parquet
    chunks them: what a file records of itself and is checked against on read."""
    import hashlib

    import numpy as np

    h = hashlib.sha256()
    for name, column in zip(table.column_names, table.columns):
        h.update(f"{name}\0{column.type}\0{len(column)}\0".encode())
        column = column.combine_chunks() if column.num_chunks != 1 else column.chunk(0)
        if (
            pa.types.is_floating(column.type)
            or pa.types.is_integer(column.type)
            or pa.types.is_boolean(column.type)
        ):
            values = column.to_numpy(zero_copy_only=False)
            valid = np.asarray(column.is_valid().to_numpy(zero_copy_only=False), dtype=np.uint8)
            h.update(np.ascontiguousarray(values).tobytes())
            h.update(valid.tobytes())
        else:
            h.update(to_json(column.to_pylist()).encode())
    return h.hexdigest()


def arrow_table(frame, null_types: Mapping[str, str] | None = None) -> pa.Table:
    """``frame`` as an Arrow table, without the frame's ``attrs`` (which pandas would store
    in the table's metadata and give back to every frame read from it: a runs table's
    ``attrs`` hold the runs' parameters, which the file records in its own metadata).
    ``null_types`` names the Arrow type (``float64``, ``string``, ...) of columns that may
    be all null here and hold values elsewhere."""
    attrs = frame.attrs
    try:
        frame.attrs = {}
        table = pa.Table.from_pandas(frame, preserve_index=False)
    finally:
        frame.attrs = attrs
    for name, type_name in (null_types or {}).items():
        i = table.schema.get_field_index(name)
        if i >= 0 and pa.types.is_null(table.schema.field(i).type):
            table = table.set_column(i, name, table.column(i).cast(pa.type_for_alias(type_name)))
    return table


def write_table(
    frame,
    path: str | os.PathLike,
    metadata: Mapping[str, Any],
    null_types: Mapping[str, str] | None = None,
) -> Path:
    """Write ``frame`` (a pandas DataFrame) to ``path`` as Parquet, atomically.

    The write is atomic (:func:`write_atomically`). ``metadata`` is stored as JSON under the
    schema key ``frictionride``, with the row count (``n_rows``) and the content checksum
    (``content_sha256``, :func:`content_digest`) that :func:`read_verified` checks.
    """
    from . import __version__

    path = Path(path)
    table = arrow_table(frame, null_types)
    doc = {
        "version": __version__,
        **metadata,
        "n_rows": table.num_rows,
        "content_sha256": content_digest(table),
    }
    meta = dict(table.schema.metadata or {})
    meta[METADATA_KEY] = to_json(doc).encode()
    table = table.replace_schema_metadata(meta)
    return write_atomically(path, lambda tmp: pq.write_table(table, tmp))


def read_verified(path: str | os.PathLike) -> tuple[pa.Table, dict]:
    """Read a Parquet file written by :func:`write_table` and check it against what it
    recorded: ``(table, metadata)``; :class:`DamagedFileError` saying what is wrong otherwise.
    A file without a recorded checksum (written by an older version) is checked for
    readability only."""
    path = Path(path)
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise DamagedFileError(f"unreadable: {reason}") from None
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    try:
        meta = json.loads(raw) if raw else {}
    except ValueError:
        raise DamagedFileError("its frictionride metadata is not valid JSON") from None
    rows = meta.get("n_rows")
    if rows is not None and rows != table.num_rows:
        raise DamagedFileError(f"holds {table.num_rows} rows, recorded {rows}")
    digest = meta.get("content_sha256")
    if digest is not None and digest != content_digest(table):
        raise DamagedFileError("its content does not match its recorded checksum")
    return table, meta


def read_metadata(path: str | os.PathLike) -> dict:
    """The frictionride JSON document stored in a Parquet file's schema metadata."""
    schema = pq.read_schema(path)
    raw = (schema.metadata or {}).get(METADATA_KEY)
    return json.loads(raw) if raw else {}
