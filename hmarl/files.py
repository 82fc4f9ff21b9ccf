"""Files that are never left half written: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path: str | Path, write: Callable[[IO[bytes]], object], *, private: bool = False) -> None:
    """Call `write` on a temporary file beside `path`, flush it to disk, then rename it to `path`.

    A reader sees the old file or the whole new one, never a part. The file gets the permissions an ordinary
    `open` would give it (a temporary file's own are the owner's only), or with `private` stays its owner's
    only (0600: a study's data and secrets).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o600 if private else 0o666 & ~_umask())
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: str | Path, data: bytes, *, private: bool = False) -> None:
    write_atomic(path, lambda stream: stream.write(data), private=private)


def write_text_atomic(path: str | Path, text: str, *, private: bool = False) -> None:
    write_bytes_atomic(path, text.encode("utf-8"), private=private)


def write_json_atomic(path: str | Path, data: Any, *, private: bool = False) -> None:
    write_text_atomic(path, json.dumps(data, indent=1) + "\n", private=private)
