"""Checkpoints: everything a run needs to continue exactly, in one file written whole or not at all.

A checkpoint holds a format version, the hmarl version, the resolved configuration, the seed, the number of
episodes done, the learner's `state_dict()` (tables and counters; or networks, optimisers, target networks,
replay buffers and their generators, the epsilon schedule's position), the executor's generator and the
environment's state (its generator, the simulator's numbers drawn ahead, the user). They are taken between
episodes, so no dialogue is ever in progress in one.

Files are `DIR/checkpoints/episode-00001000.json` for learners whose state is plain data (the table: read back
without torch) and `.pt` (`torch.save`, read with `weights_only=True`) for those holding tensors. Each is
written to a temporary file, flushed and renamed; a run killed while writing one leaves the previous
checkpoint intact.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from hmarl.errors import ConfigError
from hmarl.files import write_atomic, write_bytes_atomic
from hmarl.version import __version__

FORMAT = 1
"""The layout of the payload; a checkpoint of another format is refused."""
_NAME = re.compile(r"^episode-(\d{8,})\.(json|pt)$")
_KEYS = ("format", "experiment", "seed", "episode", "learner_kind", "learner", "executor_rng", "env")


def folder(run: Path) -> Path:
    return run / "checkpoints"


def listed(run: Path) -> list[Path]:
    """The run's checkpoints, oldest first (temporary files of an interrupted write are not among them)."""
    found = [p for p in folder(run).glob("episode-*") if _NAME.match(p.name)]
    return sorted(found, key=lambda p: int(_NAME.match(p.name).group(1)))  # type: ignore[union-attr]


def latest(run: Path) -> Path | None:
    found = listed(run)
    return found[-1] if found else None


def latest_episode(run: Path) -> int | None:
    """The episodes done at the run's last checkpoint (from its name, without reading it); None if none."""
    found = latest(run)
    return None if found is None else int(_NAME.match(found.name).group(1))  # type: ignore[union-attr]


def write(run: Path, payload: dict[str, Any], *, torch_format: bool, keep: int) -> Path:
    """Write a checkpoint of `payload` (which names its `episode`), then delete all but the `keep` latest."""
    payload = {"format": FORMAT, "hmarl": __version__, **payload}
    suffix = "pt" if torch_format else "json"
    path = folder(run) / f"episode-{payload['episode']:08d}.{suffix}"
    if torch_format:
        import torch

        write_atomic(path, lambda stream: torch.save(payload, stream))
    else:
        write_bytes_atomic(path, json.dumps(payload).encode("utf-8"))
    for old in listed(run)[:-keep]:
        old.unlink(missing_ok=True)
    return path


def read(path: Path) -> dict[str, Any]:
    """A checkpoint's payload; a missing, truncated, corrupt or foreign file is a `ConfigError` naming it."""
    where = str(path)
    if not path.is_file():
        raise ConfigError(where, "<file>", "no such checkpoint")
    try:
        if path.suffix == ".pt":
            import torch

            payload = torch.load(path, weights_only=True)
        else:
            payload = json.loads(path.read_bytes().decode("utf-8"))
    except Exception as error:
        raise ConfigError(
            where, "<file>", f"cannot be read as a checkpoint (truncated or corrupt: {error})"
        ) from None
    if not isinstance(payload, dict) or not all(key in payload for key in _KEYS):
        raise ConfigError(where, "<file>", "is not an hmarl checkpoint")
    if payload["format"] != FORMAT:
        raise ConfigError(
            where,
            "format",
            f"checkpoint format {payload['format']!r}; this hmarl ({__version__}) reads {FORMAT}",
        )
    return payload
