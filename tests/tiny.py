"""A two-level domain small enough to count by hand, and a writer for broken variants of it."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

TINY: dict[str, Any] = {
    "domain": "tiny",
    "variables": {"Step": ["start", "middle", "done"], "Flag": ["off", "on"]},
    "nonverbal_actions": {"Wave": "waves", "None": "makes no gesture"},
    "user_acts": {"ok": "Okay."},
    "verbal_actions": {
        "Go": {"say": "Let's go.", "effects": {"Step": "middle"}},
        "Finish": {"say": "Done.", "effects": {"Step": "done"}},
    },
    "subtasks": {
        "root": {
            "id": [0, 0],
            "variables": ["Step"],
            "verbal": ["Finish"],
            "nonverbal": ["None"],
            "children": ["leaf"],
            "terminal": {"Step": "done"},
            "constraints": [
                {"when": {"Step": "start"}, "children": ["leaf"]},
                {"when": {"Step": "middle"}, "verbal": ["Finish"]},
            ],
        },
        "leaf": {
            "id": [1, 0],
            "variables": ["Step", "Flag"],
            "verbal": ["Go"],
            "nonverbal": ["Wave", "None"],
            "terminal": {"Step": "middle"},
            "constraints": [{"when": {"Step": "start"}, "verbal": ["Go"], "nonverbal": ["Wave", "None"]}],
        },
    },
    "reward": {"terminal": 10, "repeated_state": -10, "imitation": 1},
}


def tiny() -> dict[str, Any]:
    return copy.deepcopy(TINY)


def write(tmp_path: Path, document: dict[str, Any] | str, name: str = "tiny.yaml") -> Path:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else yaml.safe_dump(document, sort_keys=False))
    return path
