"""Errors that are the user's to fix: the CLI prints them as one line and exits with status 2 (`hrl.errors` re-exports
them). They live in the bottom layer so that envs, options and hrl all raise the same classes.

Everything else (a bug in hrl) keeps its traceback. Each class subclasses ValueError, so callers
that catch ValueError for bad input keep working.
"""

from __future__ import annotations


class UserError(ValueError):
    """A mistake in the user's input (a flag, a file, a folder): one line that says what to do."""


class CheckpointError(UserError):
    """A checkpoint file that cannot be used: unreadable, unsafe, malformed, or for another option."""


class ConfigError(UserError):
    """A config file or dict that is not JSON, has an unknown key, or a value of the wrong type."""


class RunFolderError(UserError):
    """A run folder that already holds a run (without --resume) or is in use by another process."""
