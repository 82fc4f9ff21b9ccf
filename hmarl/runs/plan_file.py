"""A command's plan file in its output directory, and the directory's ownership: what `hmarl train --seeds`,
`compare`, `reproduce` and `study` were asked to do, so that `--resume DIR` continues it as planned.

Every command writes, reads and checks its file through one `PlanFile`: its fields are a
`hmarl.reader.Settings` group, declared once and read as every file of hmarl is; `claim` is the one rule of
who may write into a directory (a new or empty one, the command's own to resume, or its own files replaced
with `--force`).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

from hmarl.errors import ConfigError, DomainError, combine
from hmarl.files import write_json_atomic
from hmarl.reader import Reader, Settings

Group = TypeVar("Group", bound=Settings)


@dataclass(frozen=True)
class PlanFile(Generic[Group]):
    """A view's plan file in its output directory, and the directory's ownership.

    Args:
        name: the file's name, e.g. `study_plan.json`.
        what: the directory as the errors call it, e.g. `a study directory`.
        fields: the plan's settings (the file is their JSON mapping).
        outputs: what the view writes into its directory (all that `--force` may remove), beside the plan.
        forced: whether the view's command has `--force`, to replace what is there.
    """

    name: str
    what: str
    fields: type[Group]
    outputs: tuple[str, ...]
    forced: bool = False

    def read(self, out: Path) -> Group:
        """The plan of the directory `out`, checked field by field, or an error naming each mistake in it."""
        file = out / self.name
        try:
            raw = json.loads(file.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(str(out), "--resume", f"is not {self.what} (no {self.name})") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise ConfigError(str(file), "<file>", f"not {self.what}'s plan ({error})") from None
        reader = Reader(str(file), error=ConfigError)
        given = reader.mapping(raw, "<file>")
        mistakes = [reader.fail(name, "missing") for name in required(self.fields) if name not in given]
        try:
            plan = reader.settings(self.fields, given, "")
        except DomainError as error:
            mistakes.append(error)
        if mistakes:
            raise combine(mistakes)
        return plan

    def write(self, out: Path, plan: Group) -> None:
        write_json_atomic(out / self.name, plain(plan))

    def claim(self, out: Path, plan: Group, *, resume: bool, force: bool = False) -> None:
        """Make `out` the view's directory before anything runs: with `resume`, the plan saved there must be
        `plan`; else `out` must be new or empty, unless `force` replaces the view's own files there (and
        nothing else); then `plan` is written."""
        if resume and force:
            raise ConfigError("command line", "--resume/--force", "give one of them, not both")
        if resume:
            saved = self.read(out)
            if saved != plan:
                raise ConfigError(
                    str(out / self.name),
                    "<file>",
                    f"planned as {plain(saved)}, not {plain(plan)}: resume it as it is",
                )
            return
        if out.exists() and not out.is_dir():
            raise ConfigError(str(out), "--out", "is a file, not a directory")
        if out.is_dir() and any(out.iterdir()):
            if not force:
                raise ConfigError(str(out), "--out", f"already holds files: {self._instead()}")
            self._clear(out)
        out.mkdir(parents=True, exist_ok=True)
        self.write(out, plan)

    def _instead(self) -> str:
        known = self.what.removeprefix("a ").removesuffix(" directory")
        other = "replace it with --force" if self.forced else "choose another --out"
        return f"continue that {known} with --resume DIR, or {other}"

    def _clear(self, out: Path) -> None:
        owned = (self.name, *self.outputs)
        others = sorted(path.name for path in out.iterdir() if path.name not in owned)
        if not (out / self.name).is_file() or others:
            raise ConfigError(
                str(out),
                "--force",
                f"is not {self.what}, not replaced"
                + (f" (it holds {', '.join(others[:3])})" if others else f" (no {self.name})"),
            )
        for name in owned:
            path = out / name
            if path.is_dir():
                shutil.rmtree(path)
            else:
                path.unlink(missing_ok=True)


def required(fields: type[Settings]) -> list[str]:
    """The fields a plan file must hold: all but those whose default is None (absent: not asked for)."""
    return [field.name for field in dataclasses.fields(fields) if field.default is not None]  # type: ignore[arg-type]


def plain(group: Settings) -> dict[str, Any]:
    """A settings group as JSON data: its fields by name, tuples as lists."""
    return {
        field.name: list(value) if isinstance(value := getattr(group, field.name), tuple) else value
        for field in dataclasses.fields(group)  # type: ignore[arg-type]
    }
