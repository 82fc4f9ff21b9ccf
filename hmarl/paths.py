"""Where the shipped configuration files live (the repository's `configs/`, next to the package)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
QUIZ_DOMAIN = CONFIGS / "domains" / "quiz.yaml"
QUIZ_GESTURE_AWARE = CONFIGS / "domains" / "quiz_gesture_aware.yaml"
"""The Quiz whose subtasks also see the user's last recognised gesture (beyond the paper)."""
QUIZ_USERS = CONFIGS / "sim" / "quiz_users.yaml"
CHECKPOINTS = ROOT / "checkpoints"
SHIPPED_POLICY = CHECKPOINTS / "quiz_joint"
"""The small trained Quiz policy that ships (checkpoints/README.md says how it was made)."""
