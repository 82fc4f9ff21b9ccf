"""The one error a domain or configuration file raises when it is wrong."""

from __future__ import annotations


class DomainError(ValueError):
    """A mistake in a domain (or simulator) file, naming the file, the key path and the bad value."""

    def __init__(self, file: str, key: str, message: str) -> None:
        self.file = file
        self.key = key
        self.message = message
        super().__init__(f"{file}: {key}: {message}")
