"""A sweep folder that checks itself: its layout, the verification of its group files, their
mending, and the advisory locks that keep two sweeps of one folder from computing a group
twice.

Layout::

    DIR/spec.toml              the resolved spec (every axis as its list of values)
    DIR/runs/group-<id>.parquet one file per group of runs, written atomically
    DIR/surface.parquet, DIR/optimum.parquet   the aggregates
    DIR/set_aside/             files a repair moved out of runs/ (never deleted)
    DIR/.locks/                advisory locks of groups being computed

Every file a sweep writes (the group files, ``spec.toml``, the aggregates) has a whole-file
checksum beside it, ``_<name>.sha256`` (:func:`frictionride.storage.write_checksum`), checked
before anything in the file is parsed. Every group file also records its row count and a
SHA-256 of its content in its metadata (:func:`frictionride.storage.write_table`). A file
whose bytes fail their checksum, that cannot be parsed, whose rows or content differ from
those recorded, or that is not named after the group it holds, is not trusted. Files written
before whole-file checksums were recorded have no sidecar; they are read, checked by their
content checksum, and noted (:meth:`FolderState.notes`).
"""

from __future__ import annotations

import dataclasses
import errno
import fcntl
import os
import shutil
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from . import arithmetic, storage
from .errors import ParameterError
from .spec import SpecError, SweepSpec, null_column_types

RUNS = "runs"
SPEC_FILE = "spec.toml"
SET_ASIDE = "set_aside"
LOCKS = ".locks"
GROUP_PREFIX = "group-"
GROUP_SUFFIX = ".parquet"


def group_path(directory: str | os.PathLike, gid: str) -> Path:
    return Path(directory) / RUNS / f"{GROUP_PREFIX}{gid}{GROUP_SUFFIX}"


def _gid_of_name(path: Path) -> str | None:
    name = path.name
    if name.startswith(GROUP_PREFIX) and name.endswith(GROUP_SUFFIX):
        return name[len(GROUP_PREFIX) : -len(GROUP_SUFFIX)]
    return None


def runs_files(directory: str | os.PathLike) -> list[Path]:
    """The files of the ``DIR/runs`` Parquet dataset, sorted (hidden and ``_`` files, such
    as an interrupted write's temporary, are not part of it)."""
    folder = Path(directory) / RUNS
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith((".", "_")))


@dataclass(frozen=True)
class FileCheck:
    """What one file of ``runs/`` holds, and why it cannot be trusted (``problem``)."""

    path: Path
    group_id: str | None  # the group its metadata names (None if unreadable or plain)
    n_rows: int | None
    run_ids: tuple[str, ...]
    problem: str | None  # None: a sound group file
    #: the arithmetic the group was computed with (its metadata's ``arithmetic``; None when
    #: written before frictionride recorded it)
    arithmetic: dict | None = field(default=None, compare=False)
    #: its bytes passed their whole-file checksum (False: it has none, or is damaged)
    whole_file: bool = field(default=False, compare=False)
    table: object = field(default=None, repr=False, compare=False)  # pyarrow Table, if kept

    @property
    def sound(self) -> bool:
        return self.problem is None


def check_file(path: str | os.PathLike, keep_table: bool = False) -> FileCheck:
    """Verify one group file: readable, its rows and content checksum as recorded, named after
    its group. Files written before checksums were recorded are verified by readability and
    row count only."""
    path = Path(path)
    try:
        table, meta, whole_file = storage.read_verified(path)
    except storage.DamagedFileError as exc:
        return FileCheck(path, None, None, (), str(exc))
    gid = meta.get("group_id")
    ids = (
        tuple(str(x) for x in table.column("run_id").to_pylist())
        if "run_id" in table.column_names
        else ()
    )
    if "kind" not in meta:  # a plain Parquet table (an analyst's own runs): read as it is
        return FileCheck(
            path,
            None,
            table.num_rows,
            ids,
            "holds a run_id twice" if len(set(ids)) != len(ids) else None,
            whole_file=whole_file,
            table=table if keep_table else None,
        )
    if meta.get("kind") != "sweep_runs" or gid is None or not ids:
        return FileCheck(path, gid, table.num_rows, ids, "not a group file written by a sweep")
    if len(set(ids)) != len(ids):
        return FileCheck(path, gid, table.num_rows, ids, "holds a run_id twice")
    if _gid_of_name(path) != gid:
        return FileCheck(
            path,
            gid,
            table.num_rows,
            ids,
            f"holds group {gid}, whose file is {group_path('.', gid).name}",
            meta.get("arithmetic"),
            whole_file,
        )
    return FileCheck(
        path,
        gid,
        table.num_rows,
        ids,
        None,
        meta.get("arithmetic"),
        whole_file,
        table if keep_table else None,
    )


@dataclass
class FolderState:
    """The verified state of ``DIR/runs``: sound group files by group id, and the rest."""

    directory: Path
    sound: dict[str, FileCheck] = field(default_factory=dict)
    damaged: list[FileCheck] = field(default_factory=list)  # unreadable, or not as recorded
    strays: list[FileCheck] = field(default_factory=list)  # sound content, wrong name
    duplicates: list[tuple[str, list[Path]]] = field(default_factory=list)  # run_id, files

    @property
    def clean(self) -> bool:
        return not (self.damaged or self.strays or self.duplicates)

    def notes(self) -> list[str]:
        """What a reader should know that does not stop it: sound group files that carry no
        whole-file checksum (written before frictionride recorded one; a plain table of an
        analyst's own never had one)."""
        bare = [c.path.name for c in self.sound.values() if c.group_id and not c.whole_file]
        if not bare:
            return []
        named = ", ".join(bare[:3]) + (f" and {len(bare) - 3} more" if len(bare) > 3 else "")
        return [
            f"note: {len(bare)} file(s) of {self.directory / RUNS} carry no whole-file "
            f"checksum ({named}; written before frictionride recorded one): they are "
            "checked by their content checksum only"
        ]

    def problems(self) -> list[str]:
        """One phrase per untrusted file, naming it."""
        out = [f"{c.path.name} ({c.problem})" for c in self.damaged]
        out += [f"{c.path.name} ({c.problem})" for c in self.strays]
        for rid, paths in self.duplicates[:3]:
            out.append(f"run_id {rid} in {' and '.join(p.name for p in paths)}")
        if len(self.duplicates) > 3:
            out.append(f"{len(self.duplicates) - 3} more duplicate run_ids")
        return out

    def refusal(self) -> ParameterError:
        return ParameterError(
            "DIR",
            str(self.directory),
            f"{RUNS}/ holds files that cannot be trusted: "
            + "; ".join(self.problems())
            + f"; run `frictionride sweep --repair {self.directory}` to mend the folder "
            "(damaged groups are recomputed, stray copies set aside)",
        )


def inspect(directory: str | os.PathLike, keep_tables: bool = False) -> FolderState:
    """Verify every file of ``DIR/runs`` (``keep_tables``: keep the sound files' tables)."""
    state = FolderState(Path(directory))
    for path in runs_files(directory):
        check = check_file(path, keep_tables)
        if check.problem is None:
            # a plain table (no group recorded) is keyed by its file name
            state.sound[check.group_id or f"file:{path.name}"] = check
        elif check.group_id is not None and check.problem.startswith("holds group"):
            state.strays.append(check)
        else:
            state.damaged.append(check)
    seen: dict[str, Path] = {}
    dup: dict[str, list[Path]] = {}
    for check in state.sound.values():
        for rid in check.run_ids:
            if rid in seen:
                dup.setdefault(rid, [seen[rid]]).append(check.path)
            else:
                seen[rid] = check.path
    state.duplicates = sorted(dup.items())
    return state


def require_clean(directory: str | os.PathLike, keep_tables: bool = False) -> FolderState:
    """:func:`inspect`, refusing (ParameterError naming the files) a folder that is not clean."""
    state = inspect(directory, keep_tables)
    if not state.clean:
        raise state.refusal()
    return state


def set_aside(directory: str | os.PathLike, path: Path) -> Path:
    """Move ``path`` out of ``runs/`` into ``DIR/set_aside/`` (never overwriting), its
    whole-file checksum with it."""
    target_dir = Path(directory) / SET_ASIDE
    target_dir.mkdir(exist_ok=True)
    target = target_dir / path.name
    n = 1
    while target.exists():
        target = target_dir / f"{path.stem}.{n}{path.suffix}"
        n += 1
    try:
        os.replace(path, target)
    except FileNotFoundError:  # another process moved it first
        return target
    side = storage.checksum_path(path)
    if side.exists():
        os.replace(side, storage.checksum_path(target))
    return target


def verify_plain(directory: str | os.PathLike, name: str) -> bool:
    """Check ``DIR/name`` (``spec.toml``, an aggregate) against its whole-file checksum:
    True if it passed, False if it carries none; :class:`~frictionride.errors.ParameterError`
    naming the file if it fails."""
    path = Path(directory) / name
    try:
        return storage.verify_checksum(path)
    except storage.DamagedFileError as exc:
        raise ParameterError("DIR", str(directory), f"{name} is damaged: {exc}") from None


def load_spec(directory: str | os.PathLike) -> SweepSpec:
    """The spec of the sweep folder ``directory`` (its ``spec.toml``), checked against its
    whole-file checksum first (:func:`verify_plain`)."""
    from .spec import load

    verify_plain(directory, SPEC_FILE)
    return load(Path(directory) / SPEC_FILE)


class GroupLock:
    """An advisory, non-blocking claim on one group of a folder (``flock`` on
    ``DIR/.locks/<id>.lock``). The operating system releases it when its holder exits, so a
    killed sweep leaves no stale claim. Whoever holds it checks the group file before
    computing: the claim only keeps two live sweeps from computing one group at once."""

    def __init__(self, directory: str | os.PathLike, gid: str):
        folder = Path(directory) / LOCKS
        folder.mkdir(exist_ok=True)
        self.path = folder / f"{gid}.lock"
        self._fd: int | None = None

    def acquire(self, blocking: bool = False) -> bool:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                return False
            raise
        self._fd = fd
        return True

    def release(self, done: bool = False) -> None:
        """Give the claim up; ``done`` (the group file is written) also removes the lock
        file. Removing it is safe because whoever acquires a claim, on this file or on a new
        one, checks the group file first."""
        if self._fd is not None:
            if done:
                self.path.unlink(missing_ok=True)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


# -------------------------------------------------------------------------------------------
# a sweep's folder: its spec, its group files, its mending


class SweepDirectoryError(SpecError):
    """The output folder cannot take this sweep."""


def check_out_path(directory: Path, flag: str = "--out") -> None:
    """Refuse a folder path that cannot be made: an existing file, or a file on its way."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise SweepDirectoryError(flag, str(directory), "is a file; name a folder for the sweep")
    storage.check_creatable(directory, flag)


def check_directory(spec: SweepSpec, directory: Path, overwrite: bool) -> bool:
    """Refuse a ``directory`` that holds a different spec (unless ``overwrite``) or is not a
    sweep folder, touching nothing; True if it holds a different spec to be replaced."""
    directory = Path(directory)
    check_out_path(directory)
    spec_file = directory / SPEC_FILE
    if spec_file.exists():
        if _spec_file_damaged(spec_file):
            return False  # not trusted, so not compared: prepare_directory sets it aside
        text = spec_file.read_text()
        if text != spec.to_toml() and _recorded_adaptive(text, spec) is None:
            if not overwrite:
                raise SweepDirectoryError(
                    "--out",
                    str(directory),
                    "holds the results of a different sweep spec; choose another folder or "
                    "pass --overwrite to replace them",
                )
            return True
    elif directory.exists() and not _being_made(directory) and not overwrite:
        raise SweepDirectoryError(
            "--out",
            str(directory),
            "exists and is not a sweep folder; choose another folder or pass --overwrite",
        )
    return False


def _recorded_adaptive(text: str, spec: SweepSpec) -> SweepSpec | None:
    """``text``, a folder's spec, parsed, if it is the adaptive ``spec`` with the rounds it
    added, its budget (``budget_runs``, ``max_rounds``) aside: a budget only stops a sweep,
    so a sweep resumed with another one goes on from the same rounds. Else None."""
    from .spec import parse

    if spec.adaptive is None:
        return None
    try:
        recorded = parse(tomllib.loads(text))
    except (ValueError, ParameterError):
        return None
    if recorded.adaptive is None:
        return None

    def unbudgeted(s: SweepSpec) -> str:
        settings = dataclasses.replace(s.adaptive, budget_runs=None, max_rounds=1)
        return dataclasses.replace(s, adaptive=settings, rounds=()).to_toml()

    return recorded if unbudgeted(recorded) == unbudgeted(spec) else None


def recorded_rounds(directory: Path, spec: SweepSpec) -> tuple:
    """The rounds an adaptive sweep of ``spec`` recorded in ``directory``'s spec, if it holds
    that sweep and its spec file is sound; else none."""
    spec_file = Path(directory) / SPEC_FILE
    if spec.adaptive is None or not spec_file.exists() or _spec_file_damaged(spec_file):
        return ()
    recorded = _recorded_adaptive(spec_file.read_text(encoding="utf-8"), spec)
    return () if recorded is None else recorded.rounds


def write_spec(directory: Path, spec: SweepSpec) -> None:
    """Write ``spec`` as the folder's ``spec.toml``, atomically, with its checksum."""
    storage.write_atomically(
        Path(directory) / SPEC_FILE,
        lambda tmp: Path(tmp).write_text(spec.to_toml(), encoding="utf-8"),
        checksum=True,
    )


def _being_made(directory: Path) -> bool:
    """Whether ``directory`` holds nothing, or only what :func:`prepare_directory` makes
    before the spec is in place (an empty ``runs/``, the spec's and its checksum's temporary
    files, the checksum): another sweep of it is making it now, and this one may join it."""
    spec_file = directory / SPEC_FILE
    ours = (f".{SPEC_FILE}.", f".{storage.checksum_path(spec_file).name}.")
    for entry in directory.iterdir():
        if entry.name == RUNS and entry.is_dir() and not any(entry.iterdir()):
            continue
        if entry.name == storage.checksum_path(spec_file).name or entry.name.startswith(ours):
            continue
        return False
    return True


def _spec_file_damaged(spec_file: Path) -> str | None:
    """Why ``spec_file`` fails its whole-file checksum or cannot be read as text, or None."""
    try:
        storage.verify_checksum(spec_file)
        spec_file.read_text(encoding="utf-8")
    except storage.DamagedFileError as exc:
        return str(exc)
    except (OSError, ValueError) as exc:
        return f"unreadable: {exc}"
    return None


def prepare_directory(spec: SweepSpec, directory: Path, overwrite: bool) -> list[str]:
    """Create ``directory`` for ``spec``; refuse one that holds a different spec unless
    ``overwrite``, in which case the old runs and aggregates are removed. A ``spec.toml``
    that fails its whole-file checksum is set aside and written anew from ``spec`` (the
    groups are checked against ``spec`` anyway). Returns what it did, as messages."""
    directory = Path(directory)
    done = []
    if check_directory(spec, directory, overwrite):
        shutil.rmtree(directory / RUNS, ignore_errors=True)
        for name in ("surface.parquet", "optimum.parquet"):
            (directory / name).unlink(missing_ok=True)
            storage.checksum_path(directory / name).unlink(missing_ok=True)
    (directory / RUNS).mkdir(parents=True, exist_ok=True)
    spec_file = directory / SPEC_FILE
    damaged = _spec_file_damaged(spec_file) if spec_file.exists() else None
    if damaged:
        set_aside(directory, spec_file)
        done.append(f"set aside {SPEC_FILE} (damaged: {damaged}); written anew from the spec")
    if (
        not spec_file.exists()
        or spec_file.read_text(encoding="utf-8") != spec.to_toml()
        or not storage.checksum_path(spec_file).exists()
    ):
        write_spec(directory, spec)
    return done


def write_group(directory: Path, spec: SweepSpec, gid: str, frame) -> Path:
    """Write group ``gid``'s runs table (``frame``, as :mod:`frictionride.execution` made
    it, with the runs' parameters and the arithmetic record in its ``attrs``) to its file,
    with its whole-file checksum record."""
    from . import __version__

    record = frame.attrs.get("arithmetic")
    if not record:
        raise RuntimeError(f"group {gid}'s table carries no arithmetic record")

    return storage.write_table(
        frame,
        group_path(directory, gid),
        {
            "kind": "sweep_runs",
            "spec_name": spec.name,
            "axes": spec.axis_columns,
            "group_id": gid,
            "package_version": __version__,
            "parameters": frame.attrs.get("parameters", []),
            "arithmetic": record,
        },
        null_column_types(spec),
        checksum=True,
    )


def clear_temporaries(directory: Path, gid: str) -> None:
    """An interrupted write of group ``gid`` leaves a hidden temporary; whoever holds the
    group's claim removes it (another sweep's write in flight holds the claim)."""
    runs = Path(directory) / RUNS
    name = f"{GROUP_PREFIX}{gid}"
    # the file's and its checksum record's (``._group-<id>.parquet.sha256.*.tmp``)
    for pattern in (f".{name}*.tmp", f".{storage.CHECKSUM_PREFIX}{name}*.tmp"):
        for stale in runs.glob(pattern):
            stale.unlink(missing_ok=True)


@dataclass
class Mending:
    """What a sweep does to the files it found in ``runs/`` before it runs."""

    done: set[str]  # groups with a sound file
    restore: list[tuple[Path, Path]]  # a sound stray copy, moved into its place
    set_aside: list[tuple[Path, str]]  # files moved out of runs/, and why

    def messages(self) -> list[str]:
        out = [f"restored {src.name} as {dst.name}" for src, dst in self.restore]
        out += [f"set aside {p.name} ({why})" for p, why in self.set_aside]
        return out


def other_arithmetic(check: FileCheck, current: dict, same_machine: bool = True) -> str | None:
    """Why the group file ``check`` does not count for a sweep computing with ``current``
    (its record differs; with ``same_machine`` false the machine's fields do not count, see
    :func:`mending_of`), or None if it counts."""
    ignore = () if same_machine else arithmetic.MACHINE_FIELDS
    changed = arithmetic.differences(check.arithmetic, current, ignore)
    return f"computed with other arithmetic: {'; '.join(changed)}" if changed else None


def mending_of(
    lanes: Mapping[str, int], state: FolderState, current: dict, same_machine: bool = True
) -> Mending:
    """Decide, touching nothing, which group files a sweep of the groups ``lanes`` (group id:
    its number of runs) trusts, restores and
    sets aside (into ``DIR/set_aside/``, never deleted; their groups are recomputed).

    A group computed with other arithmetic than ``current`` (this process's: another frictionride,
    library version or compilation contract, or, with ``same_machine``, another CPU or BLAS:
    :func:`frictionride.simulation.arithmetic_record`), or written before groups recorded it,
    is set aside and recomputed, so that a folder never mixes the two silently. A Dask sweep
    passes ``same_machine=False``: its workers' machines are not the client's, and results
    from other machines agree within the cross-machine tolerance, not bit for bit."""
    involved = {p for _, paths in state.duplicates for p in paths}
    done: set[str] = set()
    aside: list[tuple[Path, str]] = [(c.path, f"damaged: {c.problem}") for c in state.damaged]
    for gid, check in state.sound.items():
        if check.path in involved:
            aside.append((check.path, "shares run_ids with another group file"))
        elif gid not in lanes:
            aside.append((check.path, "not a group of this spec"))
        elif check.n_rows != lanes[gid]:
            aside.append((check.path, f"holds {check.n_rows} runs of the group's {lanes[gid]}"))
        elif why := other_arithmetic(check, current, same_machine):
            aside.append((check.path, why))
        else:
            done.add(gid)
    restore = []
    for check in state.strays:
        gid = check.group_id
        if (
            gid in lanes
            and gid not in done
            and check.n_rows == lanes[gid]
            and check.path not in involved
            and not other_arithmetic(check, current, same_machine)
        ):
            restore.append((check.path, group_path(state.directory, gid)))
            done.add(gid)
        else:
            aside.append((check.path, f"a stray copy: {check.problem}"))
    return Mending(done, restore, aside)


def apply_mending(directory: Path, mending: Mending) -> None:
    """Carry ``mending`` out: first every file set aside (a damaged file in a group's place
    among them), then every sound copy restored into its group's place."""
    for path, _ in mending.set_aside:
        set_aside(directory, path)
    for src, dst in mending.restore:
        # a restored copy passed its own content checksum (and its whole-file one, if it
        # had one); its record names the file, so it is made anew for the file's new name,
        # before the file moves there (as every record is written before its file)
        storage.write_checksum(dst, src)
        os.replace(src, dst)
        storage.checksum_path(src).unlink(missing_ok=True)


def sound_group(
    directory: Path, gid: str, n_runs: int, current: dict | None = None, same_machine=True
) -> bool:
    """Group ``gid`` has a sound file of its ``n_runs`` runs (computed with the arithmetic
    ``current``, if given: :func:`other_arithmetic`)."""
    path = group_path(directory, gid)
    if not path.exists():
        return False
    check = check_file(path)
    if current is not None and other_arithmetic(check, current, same_machine):
        return False
    return check.sound and check.n_rows == n_runs
