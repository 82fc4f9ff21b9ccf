"""Where the shipped files live: the repository's `configs/` and `checkpoints/`, next to the package in a
clone; in an installed wheel, their copies in the package (`hmarl/_shipped`, put there at build time:
pyproject.toml).

`experiment(name)` is how a command names a shipped experiment without a path (`hmarl train
quiz_joint_tabular`).
"""

from __future__ import annotations

from pathlib import Path

from hmarl.errors import ConfigError

PACKAGE = Path(__file__).resolve().parent
_SHIPPED = PACKAGE / "_shipped"
ROOT = _SHIPPED if _SHIPPED.is_dir() else PACKAGE.parent
"""The clone's root, or the installed package's copy of its shipped files."""
CONFIGS = ROOT / "configs"
EXPERIMENTS = CONFIGS / "experiments"
QUIZ_DOMAIN = CONFIGS / "domains" / "quiz.yaml"
QUIZ_GESTURE_AWARE = CONFIGS / "domains" / "quiz_gesture_aware.yaml"
"""The Quiz whose subtasks also see the user's last recognised gesture (beyond the paper)."""
QUIZ_USERS = CONFIGS / "sim" / "quiz_users.yaml"
CHECKPOINTS = ROOT / "checkpoints"
SHIPPED_POLICY = CHECKPOINTS / "quiz_joint"
"""The small trained Quiz policy that ships (checkpoints/README.md says how it was made)."""


def experiment(given: str | Path) -> Path:
    """An experiment file as a command names it: a path that exists wins; a bare name that is no file (with or
    without `.yaml`) names a shipped experiment, `configs/experiments/NAME.yaml`, or is a `ConfigError` that
    lists them; a path of several parts is taken as given (its reader says if it does not exist)."""
    path = Path(given)
    if path.exists() or len(path.parts) != 1:
        return path
    shipped = EXPERIMENTS / (path.name if path.suffix in (".yaml", ".yml") else f"{path.name}.yaml")
    if shipped.is_file():
        return shipped
    names = ", ".join(sorted(file.stem for file in EXPERIMENTS.glob("*.yaml")))
    raise ConfigError(str(given), "CONFIG", f"no such file, nor a shipped experiment (they are: {names})")
