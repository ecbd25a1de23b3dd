"""Exceptions with messages that name the parameter, its value and what is allowed."""

from __future__ import annotations


class FrictionRideError(Exception):
    """Base class of every error frictionride raises on purpose."""


def shown(value) -> str:
    """``value`` as a message shows it: a number plainly (a numpy scalar as the Python number
    it holds, ``nan`` rather than ``np.float64(nan)``; a float as its exact repr), a string
    quoted, so that a stray space shows."""
    if getattr(value, "shape", None) == () and hasattr(value, "item"):  # numpy scalar or 0-d
        value = value.item()
    if isinstance(value, list):
        return "[" + ", ".join(shown(v) for v in value) + "]"
    if isinstance(value, tuple):
        return "(" + ", ".join(shown(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{shown(k)}: {shown(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _shown_key(key) -> str:
    # a key is shown as typed; quoted where it has spaces at its ends or is empty, which
    # would not show otherwise
    key = str(key)
    return key if key and key == key.strip() else repr(key)


class ParameterError(FrictionRideError, ValueError):
    """A parameter value, key or input file is not acceptable.

    The message, ``key = value: allowed``, names the key, the offending value and what is
    allowed.
    """

    def __init__(self, key: str, value, allowed: str):
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(f"{_shown_key(key)} = {shown(value)}: {allowed}")

    def __reduce__(self):
        # made again from its three parts where it is unpickled (a refusal raised in a
        # loky or Dask worker reaches the sweep as itself, and the CLI as exit 2)
        return (type(self), (self.key, self.value, self.allowed))


class FolderNote(UserWarning):
    """Something a reader of a sweep folder should know that does not stop it (files that
    carry no whole-file checksum); the CLI prints it as a ``frictionride: note:`` line."""


class ProfileError(ParameterError):
    """A measured irregularity profile cannot be used."""
