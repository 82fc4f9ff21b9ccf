"""The errors a bad input file raises: each names the file, the key path and the bad value."""

from __future__ import annotations


class DomainError(ValueError):
    """A mistake in a domain (or simulator) file, naming the file, the key path and the bad value; with
    `others`, the file's further mistakes, found in the same reading (one line each)."""

    def __init__(self, file: str, key: str, message: str, others: tuple[DomainError, ...] = ()) -> None:
        self.file = file
        self.key = key
        self.message = message
        self.others = others
        super().__init__("\n".join(f"{each.file}: {each.key}: {each.message}" for each in self.every()))

    def every(self) -> tuple[DomainError, ...]:
        """This mistake and the others, in the order found."""
        return (self, *self.others)

    def __reduce__(self) -> tuple[type[DomainError], tuple[str, str, str, tuple[DomainError, ...]]]:
        """Rebuilt from its parts, so that a worker process's error reaches the parent as it was."""
        return (type(self), (self.file, self.key, self.message, self.others))


def combine(mistakes: list[DomainError]) -> DomainError:
    """Every mistake found in one reading of a file, as one error (of the first one's kind) that lists them
    all."""
    every = [one for mistake in mistakes for one in mistake.every()]
    first = every[0]
    others = tuple(type(one)(one.file, one.key, one.message) for one in every[1:])
    return type(first)(first.file, first.key, first.message, others)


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
