"""The one reader of hmarl's YAML files: domains, user simulators, gesture mappings and experiments.

A `Reader` carries a file's name and the kind of error it raises (`DomainError`, or `ConfigError` for
experiments), so that every check names the file, the key path and the bad value in one line: `file: key:
message`. Its checks are the only ones: a mapping, a list, text, a number, a probability, a range, known and
required keys, a file path, and a group of settings.

A group of settings is a frozen dataclass deriving from `Settings`, each field declared once with its type
(the annotation: a number, a whole number, true/false, one of a `Literal`'s values, a list of whole numbers,
or null where it allows None), its default and its range (`setting(default, low=..., high=...)`). Constructing
one checks every range and choice, however it is made; `Reader.settings` reads a YAML mapping into one and
names the key whose value is wrong. Rules between settings are a group's `check`.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

from hmarl.errors import DomainError, combine

Group = TypeVar("Group", bound="Settings")
Known = TypeVar("Known")


@dataclass(frozen=True)
class Bound:
    """A setting's range: `low` and `high` (either may be None), each closed unless said open."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False

    def holds(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        return self.high is None or (value < self.high if self.open_high else value <= self.high)

    def text(self, *, whole: bool = False) -> str:
        """The range in words; `whole`, of a whole number."""
        low, high = self.low, self.high
        if low == -math.inf and high == math.inf:
            return "finite"
        if whole and low is not None and high is not None and not (self.open_low or self.open_high):
            return f"a whole number from {low:g} to {high:g}"
        if low is not None and high is not None:
            return f"in {'(' if self.open_low else '['}{low:g}, {high:g}{')' if self.open_high else ']'}"
        if low is not None:
            return "positive" if low == 0 and self.open_low else f"at least {low:g}"
        return f"at most {high:g}"


def setting(
    default: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    open_low: bool = False,
    open_high: bool = False,
    finite: bool = False,
) -> Any:
    """A field of a `Settings` group: its default and its range (for a list, the range of each item);
    `finite` for any number but infinities and NaN."""
    if finite:
        low, high, open_low, open_high = -math.inf, math.inf, True, True
    bound = None if low is None and high is None else Bound(low, high, open_low, open_high)
    return field(default=default, metadata={"bound": bound})


class Settings:
    """A group of settings (see the module docstring): ranges and choices checked on construction."""

    def __post_init__(self) -> None:
        for name, hint, bound in _declared(type(self)):
            value = getattr(self, name)
            if value is None:
                continue
            choices = _choices(hint)
            if choices and value not in choices:
                raise ValueError(f"{name} must be one of {', '.join(map(str, choices))}, got {value!r}")
            if bound is not None:
                items = value if isinstance(value, tuple) else (value,)
                if not all(
                    isinstance(item, int | float) and _finite_or_bounded(item, bound) for item in items
                ):
                    whole = hint is int or hint == int | None
                    what = (
                        f"a list of values {bound.text()}"
                        if isinstance(value, tuple)
                        else bound.text(whole=whole)
                    )
                    raise ValueError(f"{name} must be {what}, got {value!r}")
        self.check()

    def check(self) -> None:
        """Rules between settings; raise `ValueError` naming them."""


def _refusal(cls: type[Settings], values: Mapping[str, Any]) -> ValueError | None:
    """Why a group refuses `values`, or None where it takes them."""
    try:
        cls(**values)
    except ValueError as error:
        return error
    return None


def _finite_or_bounded(value: float, bound: Bound) -> bool:
    return not math.isnan(value) and bound.holds(value)


def _declared(cls: type) -> tuple[tuple[str, Any, Bound | None], ...]:
    """A group's fields: name, type, range (worked out once per class, and kept on it)."""
    found: tuple[tuple[str, Any, Bound | None], ...] | None = cls.__dict__.get("_declared")
    if found is None:
        hints = typing.get_type_hints(cls)
        found = tuple(
            (f.name, hints[f.name], f.metadata.get("bound")) for f in dataclasses.fields(cls) if f.init
        )
        type.__setattr__(cls, "_declared", found)
    return found


def _choices(hint: Any) -> tuple[Any, ...]:
    if typing.get_origin(hint) in (Union, types.UnionType):
        for option in typing.get_args(hint):
            if typing.get_origin(option) is Literal:
                return typing.get_args(option)
    return typing.get_args(hint) if typing.get_origin(hint) is Literal else ()


def _required(cls: type) -> list[str]:
    """A group's fields that have no default."""
    return [
        f.name
        for f in dataclasses.fields(cls)
        if f.init and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]


def _join(key: str, name: Any) -> str:
    return f"{key}.{name}" if key else str(name)


def shown(raw: Any) -> str:
    """A value as an error message shows it: its repr, cut at 60 characters."""
    text = repr(raw)
    return text if len(text) <= 60 else text[:57] + "..."


class Mistakes:
    """The mistakes found in one reading of a file, so that a run reports them all, not the first: each part
    of the file is read inside `with mistakes.part():`, which keeps the part's `DomainError` and goes on;
    `check` raises every one kept as one error. A part that depends on one that failed is not read (it would
    only repeat the mistake)."""

    def __init__(self) -> None:
        self.found: list[DomainError] = []

    @contextmanager
    def part(self) -> Iterator[None]:
        try:
            yield
        except DomainError as error:
            self.found.append(error)

    def check(self) -> None:
        if self.found:
            raise combine(self.found)


class Reader:
    """The checks of one file; every failure is `error(file, key, message)`.

    Args:
        file: the file's name, as the errors show it.
        error: `DomainError` (domains, simulators, mappings) or `ConfigError` (experiments, run files).
    """

    def __init__(self, file: str, *, error: type[DomainError] = DomainError) -> None:
        self.file = file
        self.error = error

    def fail(self, key: str, message: str) -> DomainError:
        return self.error(self.file, key, message)

    def known(self, name: Any, names: Mapping[Any, Known], key: str, what: str) -> Known:
        """`names[name]`, or an error naming `key`: no `what` of the file is called `name`."""
        if name not in names:
            raise self.fail(key, f"unknown {what} {name!r}")
        return names[name]

    def mapping(self, raw: Any, key: str) -> Mapping[Any, Any]:
        if not isinstance(raw, Mapping):
            raise self.fail(key, f"expected a mapping, got {shown(raw)}")
        return raw

    def listing(self, raw: Any, key: str) -> list[Any]:
        if not isinstance(raw, list):
            raise self.fail(key, f"expected a list, got {shown(raw)}")
        return raw

    def text(self, raw: Any, key: str) -> str:
        if not isinstance(raw, str) or not raw:
            raise self.fail(key, f"expected a non-empty string, got {shown(raw)}")
        return raw

    def number(self, raw: Any, key: str) -> float:
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise self.fail(key, f"expected a number, got {shown(raw)}")
        return float(raw)

    def probability(self, raw: Any, key: str) -> float:
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not 0.0 <= raw <= 1.0:
            raise self.fail(key, f"expected a probability in [0, 1], got {shown(raw)}")
        return float(raw)

    def span(self, raw: Any, key: str) -> tuple[float, float]:
        """A range `[low, high]` of probabilities."""
        if not isinstance(raw, list) or len(raw) != 2:
            raise self.fail(key, f"expected a range [low, high] of probabilities, got {shown(raw)}")
        low, high = (self.probability(x, key) for x in raw)
        if low > high:
            raise self.fail(key, f"the range's low end exceeds its high end: {shown(raw)}")
        return (low, high)

    def keys(self, raw: Mapping[Any, Any], allowed: Iterable[str], key: str) -> None:
        """Every key of `raw` is one of `allowed` (one error naming every other)."""
        known = set(allowed)
        expected = f"unknown key (expected one of: {', '.join(sorted(known))})"
        unknown = [self.fail(_join(key, name), expected) for name in raw if name not in known]
        if unknown:
            raise combine(unknown)

    def required(self, raw: Mapping[Any, Any], names: Iterable[str], key: str) -> None:
        """Each of `names` is a key of `raw` (one error naming every one missing)."""
        missing = [self.fail(_join(key, name), "missing") for name in names if name not in raw]
        if missing:
            raise combine(missing)

    def path(self, raw: Any, key: str, *, base: Path) -> Path:
        """An existing file, named relative to `base` (the directory of the file being read)."""
        if not isinstance(raw, str):
            raise self.fail(key, f"expected a file path, got {shown(raw)}")
        path = (base / raw).resolve()
        if not path.is_file():
            raise self.fail(key, f"no such file {raw!r}")
        return path

    def settings(self, cls: type[Group], raw: Any, key: str, *, base: Path | None = None) -> Group:
        """A `Settings` group from a YAML mapping (absent or null: every default), driven by its declaration:
        every key a field, every field without a default given, every value of the field's type and range (a
        nested group read as a group, a path as an existing file relative to `base`). Every mistake is found
        before any is raised: one error lists them all, each naming its key."""
        given = self.mapping({} if raw is None else raw, key)
        hints = {name: hint for name, hint, _ in _declared(cls)}
        mistakes: list[DomainError] = [
            self.fail(_join(key, name), f"unknown key (expected one of: {', '.join(sorted(hints))})")
            for name in given
            if name not in hints
        ]
        mistakes += [self.fail(_join(key, name), "missing") for name in _required(cls) if name not in given]
        values: dict[str, Any] = {}
        for name, value in given.items():
            if name in hints:
                try:
                    values[name] = self.typed(value, hints[name], _join(key, name), base=base)
                except DomainError as error:
                    mistakes.append(error)
        needed = {name: values[name] for name in _required(cls) if name in values}
        if len(needed) == len(_required(cls)):
            mistakes += self._out_of_range(cls, needed, values, key)
        if mistakes:
            raise combine(mistakes)
        try:
            return cls(**values)
        except ValueError as error:
            raise self.fail(key or "<file>", str(error)) from None

    def _out_of_range(
        self, cls: type[Group], needed: dict[str, Any], values: dict[str, Any], key: str
    ) -> list[DomainError]:
        """The given settings that a group refuses, each named by its key: a setting is tried alone (beside
        the required ones), so that the error names the key that is out of range; one refused alone is tried
        again beside every setting accepted alone, so that a setting valid only together with another (a grid
        with the settings it crosses) is not blamed for the other's absence. A rule that the required settings
        break among themselves is one error, at the group's key."""
        if _refusal(cls, values) is None:
            return []
        among = _refusal(cls, needed)
        optional = [name for name in values if name not in needed]
        if among is not None and all(_refusal(cls, {**needed, name: values[name]}) for name in optional):
            return [self.fail(key or "<file>", str(among))]  # a rule the required settings break together
        refused: dict[str, ValueError] = {}
        for name, value in values.items():
            try:
                cls(**{**needed, name: value})
            except ValueError as error:
                refused[name] = error
        accepted = {name: value for name, value in values.items() if name not in refused}
        mistakes = []
        for name, alone in refused.items():
            try:
                cls(**{**needed, **accepted, name: values[name]})
            except ValueError:
                mistakes.append(self.fail(_join(key, name), str(alone)))
        return mistakes

    def typed(self, value: Any, hint: Any, key: str, *, base: Path | None = None) -> Any:
        """`value` as the annotation `hint` wants it, or an error naming `key`."""
        origin = typing.get_origin(hint)
        if origin in (Union, types.UnionType):
            options = typing.get_args(hint)
            if value is None and type(None) in options:
                return None
            others = [option for option in options if option is not type(None)]
            if len(others) == 1:
                return self.typed(value, others[0], key, base=base)
        if isinstance(hint, type) and issubclass(hint, Settings):
            return self.settings(hint, value, key, base=base)
        if hint is Path and base is not None:
            return self.path(value, key, base=base)
        if origin is Literal:
            choices = typing.get_args(hint)
            if value not in choices:
                raise self.fail(key, f"expected one of {', '.join(map(str, choices))}, got {value!r}")
            return value
        if hint is bool:
            if not isinstance(value, bool):
                raise self.fail(key, f"expected true or false, got {value!r}")
            return value
        if hint is int:
            if isinstance(value, float) and value.is_integer():  # `1e4` episodes, as a person writes them
                return int(value)
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.fail(key, f"expected a whole number, got {value!r}")
            return value
        if hint is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self.fail(key, f"expected a number, got {value!r}")
            return float(value)
        if hint is str:
            if not isinstance(value, str):
                raise self.fail(key, f"expected text, got {value!r}")
            return value
        if origin in (dict, Mapping) and typing.get_args(hint) == (str, Any):
            found = self.mapping(value, key)
            for name in found:
                if not isinstance(name, str) or not name:
                    raise self.fail(key, f"expected names as keys, got {name!r}")
            return dict(found)
        if origin is tuple and typing.get_args(hint) == (int, ...):
            if not isinstance(value, list) or any(
                isinstance(v, bool) or not isinstance(v, int) for v in value
            ):
                raise self.fail(key, f"expected a list of whole numbers, got {value!r}")
            return tuple(value)
        if origin is tuple and typing.get_args(hint) == (str, ...):
            if not isinstance(value, list) or any(not isinstance(v, str) or not v for v in value):
                raise self.fail(key, f"expected a list of names, got {value!r}")
            return tuple(value)
        raise self.fail(key, f"cannot be set here (got {value!r})")
