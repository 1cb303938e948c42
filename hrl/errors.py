"""The errors that are the user's to fix (`envs.errors`, where the bottom layer can raise them), under the name the
rest of hrl uses: the CLI prints them as one line and exits with status 2."""

from __future__ import annotations

from envs.errors import CheckpointError, ConfigError, RunFolderError, UserError

__all__ = ["CheckpointError", "ConfigError", "RunFolderError", "UserError"]
