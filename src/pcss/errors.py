"""The one error type for bad input: it always names the file and the problem."""

from __future__ import annotations

from pathlib import Path


class CloudFormatError(ValueError):
    """A point cloud file (or a table read from one) is unusable."""

    def __init__(self, path: str | Path | None, problem: str):
        self.path = None if path is None else str(path)
        self.problem = problem
        where = self.path if self.path is not None else "<in-memory table>"
        super().__init__(f"{where}: {problem}")


class ConfigError(ValueError):
    """A configuration value is wrong; the message names the key."""


class DownloadError(RuntimeError):
    """A dataset file could not be fetched or verified; the message names the dataset or URL and why."""


class ArchiveError(ValueError):
    """A downloaded archive cannot be extracted (corrupt, unsupported, unsafe member names)."""

    def __init__(self, path: str | Path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
