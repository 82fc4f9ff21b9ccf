"""The errors a bad input file raises: each names the file, the key path and the bad value."""

from __future__ import annotations


class DomainError(ValueError):
    """A mistake in a domain (or simulator) file, naming the file, the key path and the bad value."""

    def __init__(self, file: str, key: str, message: str) -> None:
        self.file = file
        self.key = key
        self.message = message
        super().__init__(f"{file}: {key}: {message}")

    def __reduce__(self) -> tuple[type[DomainError], tuple[str, str, str]]:
        """Rebuilt from its three parts, so that a worker process's error reaches the parent as it was."""
        return (type(self), (self.file, self.key, self.message))


class ConfigError(DomainError):
    """A mistake in an experiment file, a setting given on the command line, or a run directory.

    A kind of `DomainError`, so that whoever reports input errors reports both the same way.
    """


class Stopped(Exception):
    """Runs stopped by Ctrl-C before their end: the finished runs, and the stopped runs' checkpoints, are in
    `out`, so that each can be continued."""

    def __init__(self, out: object) -> None:
        self.out = out
        super().__init__(f"stopped; the runs and the stopped runs' checkpoints are in {out}")
