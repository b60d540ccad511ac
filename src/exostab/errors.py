"""The package's exception hierarchy: everything exostab raises on purpose derives from
:class:`ExostabError`, so scripts can catch one class."""

from __future__ import annotations


class ExostabError(Exception):
    """Base class of every error exostab raises deliberately."""


class ConfigError(ExostabError, ValueError):
    """A user-supplied file or value is malformed. The message names the field and what was
    expected, on one line."""


class ModelError(ExostabError):
    """A model description is inconsistent (unknown parent, duplicate name, ...)."""


class OutputError(ExostabError):
    """A result cannot be written where it was asked to go (an unwritable or missing folder, a
    file where a folder is expected, a full disk). The message names the path, on one line."""
