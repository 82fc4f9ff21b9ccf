"""The reachability search's results kept on disk, keyed by the domain file's content and the search's code.

The search takes seconds for the Quiz, which every command that loads the domain would pay. Its result depends
only on the file's bytes and on the code of `hmarl.domain`, so both are hashed into the key, and a hit is
exactly what a new search would find (including that it found nothing wrong: only successful searches are
kept). The cache lives in `$HMARL_CACHE_DIR`, else `$XDG_CACHE_HOME/hmarl`, else `~/.cache/hmarl`; where it
cannot be written, nothing is kept and nothing fails. `hmarl domain stats` always searches afresh.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
from pathlib import Path

from hmarl.domain.spec import DomainStats
from hmarl.files import write_text_atomic

_FORMAT = 1


def directory() -> Path:
    configured = os.environ.get("HMARL_CACHE_DIR")
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hmarl"


def _code_digest() -> str:
    """A digest of the domain package's sources: the search's results change only with them."""
    digest = hashlib.sha256()
    for source in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()


def key(content: bytes) -> str:
    return hashlib.sha256(b"%d\0%s\0%s" % (_FORMAT, _code_digest().encode(), content)).hexdigest()


_COUNTS = tuple(f.name for f in dataclasses.fields(DomainStats) if f.type == "int")
"""The search's counts, kept as they are; its states are kept as sorted lists."""


def load(content: bytes) -> DomainStats | None:
    """The stored search result for a domain file with these bytes, if there is a readable one."""
    path = directory() / f"analysis-{key(content)}.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return DomainStats(
            **{name: data[name] for name in _COUNTS},
            per_subtask={label: (int(a), int(b)) for label, (a, b) in data["per_subtask"].items()},
            states={name: frozenset(map(tuple, states)) for name, states in data["states"].items()},
            stacked={name: frozenset(map(tuple, states)) for name, states in data["stacked"].items()},
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None


def store(content: bytes, stats: DomainStats) -> None:
    """Keep a successful search's result (silently not, where the cache cannot be written)."""
    data = {
        **{name: getattr(stats, name) for name in _COUNTS},
        "per_subtask": {label: list(counts) for label, counts in stats.per_subtask.items()},
        "states": {name: sorted(map(list, states)) for name, states in stats.states.items()},
        "stacked": {name: sorted(map(list, states)) for name, states in stats.stacked.items()},
    }
    with contextlib.suppress(OSError):
        write_text_atomic(directory() / f"analysis-{key(content)}.json", json.dumps(data))
