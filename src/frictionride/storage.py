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


def write_atomically(path: str | os.PathLike, write, checksum: bool = False) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it to ``path``:
    a reader never sees a partial file, and an interrupted write leaves only a hidden
    temporary (dot-prefixed, so Parquet datasets skip it).

    ``checksum``: also record the file's whole-file checksum in its sidecar
    (:func:`checksum_path`), written atomically *before* the file is renamed into place. An
    interruption between the two leaves a record that matches no file (a new file not yet
    there) or that the old file fails (and is then treated as damaged and recomputed): never
    a file that passes a record made for other bytes, and never a new file without its
    record."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        # mkstemp makes the file private (0600); give it the mode any new file would get
        os.chmod(tmp, 0o666 & ~_UMASK)
        if checksum:
            write_checksum(path, tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


class DamagedFileError(OSError):
    """A file that cannot be read, or whose bytes or content are not what was recorded."""


# --------------------------------------------------------------------------------------------
# whole-file checksums: one sidecar per file, beside it

#: a sidecar's name: ``_<file name>.sha256`` (the leading ``_`` keeps it out of Parquet
#: datasets, which skip ``_`` and ``.`` files, and out of :func:`frictionride.folder.runs_files`)
CHECKSUM_PREFIX = "_"
CHECKSUM_SUFFIX = ".sha256"
#: the sidecar's format, recorded in it
CHECKSUM_FORMAT = "frictionride-sha256-1"


def checksum_path(path: str | os.PathLike) -> Path:
    """The sidecar that holds ``path``'s whole-file checksum."""
    path = Path(path)
    return path.with_name(f"{CHECKSUM_PREFIX}{path.name}{CHECKSUM_SUFFIX}")


def _bytes_digest(path: str | os.PathLike) -> tuple[int, str]:
    import hashlib

    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return size, h.hexdigest()


def _record_digest(record: Mapping[str, Any]) -> str:
    import hashlib

    body = {k: v for k, v in record.items() if k != "record_sha256"}
    return hashlib.sha256(to_json(body).encode()).hexdigest()


def write_checksum(path: str | os.PathLike, source: str | os.PathLike | None = None) -> Path:
    """Write ``path``'s sidecar (atomically) for the bytes of ``source`` (default: ``path``
    itself): its name, size and SHA-256, and a SHA-256 of the record itself."""
    path = Path(path)
    size, digest = _bytes_digest(path if source is None else source)
    record = {"format": CHECKSUM_FORMAT, "file": path.name, "size_bytes": size, "sha256": digest}
    record["record_sha256"] = _record_digest(record)
    text = to_json(record) + "\n"
    return write_atomically(
        checksum_path(path), lambda tmp: Path(tmp).write_text(text, encoding="utf-8")
    )


def verify_checksum(path: str | os.PathLike) -> bool:
    """Check ``path``'s bytes against its sidecar: True when they match, False when the file
    has no sidecar (written before frictionride recorded whole-file checksums), and
    :class:`DamagedFileError` saying what differs otherwise (the record itself damaged
    included)."""
    path = Path(path)
    side = checksum_path(path)
    try:
        raw = side.read_bytes()
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise DamagedFileError(f"its checksum record {side.name} cannot be read: {exc}") from None
    try:
        record = json.loads(raw.decode("utf-8"))
        if not isinstance(record, dict):
            raise ValueError("not a JSON object")
    except ValueError:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise DamagedFileError(f"its checksum record {side.name} is not valid JSON") from None
    if record.get("record_sha256") != _record_digest(record):
        raise DamagedFileError(f"its checksum record {side.name} fails its own checksum")
    if record.get("format") != CHECKSUM_FORMAT or record.get("file") != path.name:
        raise DamagedFileError(
            f"its checksum record {side.name} is for {record.get('file')!r} "
            f"({record.get('format')!r}), not for {path.name!r} ({CHECKSUM_FORMAT!r})"
        )
    try:
        size, digest = _bytes_digest(path)
    except FileNotFoundError:
        raise DamagedFileError("is gone (moved or removed while it was being read)") from None
    if size != record.get("size_bytes"):
        raise DamagedFileError(
            f"{size} bytes where its whole-file checksum ({side.name}) recorded "
            f"{record.get('size_bytes')}"
        )
    if digest != record.get("sha256"):
        raise DamagedFileError(f"its bytes do not match its whole-file checksum ({side.name})")
    return True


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
    checksum: bool = False,
) -> Path:
    """Write ``frame`` (a pandas DataFrame) to ``path`` as Parquet, atomically.

    The write is atomic (:func:`write_atomically`). ``metadata`` is stored as JSON under the
    schema key ``frictionride``, with the row count (``n_rows``) and the content checksum
    (``content_sha256``, :func:`content_digest`) that :func:`read_verified` checks;
    ``checksum``: with a whole-file checksum beside it (:func:`write_checksum`).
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
    return write_atomically(path, lambda tmp: pq.write_table(table, tmp), checksum=checksum)


def read_verified(path: str | os.PathLike) -> tuple[pa.Table, dict, bool]:
    """Read a Parquet file written by :func:`write_table` and check it against what was
    recorded: ``(table, metadata, whole_file)``, ``whole_file`` True when its bytes passed
    their whole-file checksum (:func:`verify_checksum`, checked before anything is parsed),
    False when it has none; :class:`DamagedFileError` saying what is wrong otherwise. A
    file's rows and content are then checked against its own metadata; a file without those
    (written by an older version) is checked for readability only. Any failure to parse
    (pyarrow, Unicode, JSON) is a damaged file, never another exception."""
    path = Path(path)
    whole_file = verify_checksum(path)
    try:
        table = pq.read_table(path)
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever a damaged file makes pyarrow raise
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise DamagedFileError(f"unreadable: {reason}") from None
    try:
        raw = (table.schema.metadata or {}).get(METADATA_KEY)
        meta = json.loads(raw) if raw else {}
        if not isinstance(meta, dict):
            raise ValueError("not a JSON object")
    except ValueError:
        raise DamagedFileError("its frictionride metadata is not valid JSON") from None
    rows = meta.get("n_rows")
    if rows is not None and rows != table.num_rows:
        raise DamagedFileError(f"holds {table.num_rows} rows, recorded {rows}")
    digest = meta.get("content_sha256")
    try:
        computed = content_digest(table) if digest is not None else None
    except (ValueError, pa.ArrowException) as exc:
        raise DamagedFileError(f"unreadable: {exc}") from None
    if digest is not None and digest != computed:
        raise DamagedFileError("its content does not match its recorded checksum")
    return table, meta, whole_file


def read_metadata(path: str | os.PathLike) -> dict:
    """The frictionride JSON document stored in a Parquet file's schema metadata."""
    schema = pq.read_schema(path)
    raw = (schema.metadata or {}).get(METADATA_KEY)
    return json.loads(raw) if raw else {}
