"""Conditions over the dialogue state: the guards of constraints L(i,j), effects, terminals and transitions F.

A condition is written in YAML as a mapping from variable to the values it may take::

    {Salutation: greeting, UserName: [unknown, filled], QuizGame: {not: [played, stopPlaying]}}

It holds when every listed variable takes one of its listed values (an empty mapping always holds). The key
`any` takes a list of conditions of which at least one must hold as well (a disjunction, e.g. "the passenger
is at its destination" as one alternative per place). A condition is compiled into index sets, so that
evaluating it on a state tuple costs a few membership tests.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hmarl.errors import DomainError

State = tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Condition:
    """A conjunction of `state[variable] in allowed` tests, on variable indices, and of one of
    `alternatives`."""

    tests: tuple[tuple[int, frozenset[int]], ...] = ()
    text: str = "always"
    alternatives: tuple[Condition, ...] = ()

    def holds(self, state: State) -> bool:
        # A plain loop, not all(...): this is the innermost test of the executor and the reachability
        # search, and a generator costs about twice as much here.
        for index, allowed in self.tests:
            if state[index] not in allowed:
                return False
        if self.alternatives:
            return any(alternative.holds(state) for alternative in self.alternatives)
        return True

    def all_tests(self) -> tuple[tuple[int, frozenset[int]], ...]:
        """Every variable test, in the alternatives too."""
        nested = tuple(test for alternative in self.alternatives for test in alternative.all_tests())
        return self.tests + nested

    @property
    def variables(self) -> frozenset[int]:
        return frozenset(index for index, _ in self.all_tests())


ALWAYS = Condition()


def parse_condition(
    raw: Any,
    *,
    file: str,
    key: str,
    variable_index: Mapping[str, int],
    values: Sequence[Sequence[str]],
) -> Condition:
    """Compile a YAML condition, raising `DomainError` on an unknown variable or value or a bad shape."""
    if raw is None:
        return ALWAYS
    if not isinstance(raw, Mapping):
        raise DomainError(file, key, f"a condition must be a mapping of variable to values, got {raw!r}")
    tests: list[tuple[int, frozenset[int]]] = []
    alternatives: list[Condition] = []
    for name, spec in raw.items():
        if name == "any":
            if not isinstance(spec, list) or not spec:
                raise DomainError(
                    file, f"{key}.any", f"expected a non-empty list of conditions, got {spec!r}"
                )
            alternatives.extend(
                parse_condition(
                    item, file=file, key=f"{key}.any[{n}]", variable_index=variable_index, values=values
                )
                for n, item in enumerate(spec)
            )
            continue
        if name not in variable_index:
            raise DomainError(file, f"{key}.{name}", f"unknown variable {name!r}")
        index = variable_index[name]
        negate = False
        if isinstance(spec, Mapping):
            if set(spec) != {"not"}:
                raise DomainError(
                    file, f"{key}.{name}", f"expected a value, a list or {{not: ...}}, got {spec!r}"
                )
            spec = spec["not"]
            negate = True
        listed = list(spec) if isinstance(spec, list) else [spec]
        if not listed:
            raise DomainError(file, f"{key}.{name}", "an empty list of values can never hold")
        chosen: set[int] = set()
        for value in listed:
            text = _value_text(value)
            if text not in values[index]:
                raise DomainError(
                    file, f"{key}.{name}", f"unknown value {text!r} (allowed: {', '.join(values[index])})"
                )
            chosen.add(list(values[index]).index(text))
        if negate:
            chosen = set(range(len(values[index]))) - chosen
        tests.append((index, frozenset(chosen)))
    text = ", ".join(f"{name}={raw[name]}" for name in raw) or "always"
    return Condition(tests=tuple(tests), text=text, alternatives=tuple(alternatives))


def _value_text(value: Any) -> str:
    """YAML reads `yes`, `no`, `null` and `0.1` as non-strings; domain values are always their text."""
    if value is True:
        return "yes"
    if value is False:
        return "no"
    if value is None:
        return "null"
    return str(value)


value_text = _value_text
