"""Loading and validating a domain file (the format of docs/domain-format.md) into a `Domain`.

Every mistake is one `DomainError` that names the file, the key path and the bad value (`hmarl.reader`, the
one reader of hmarl's YAML files, with the domain's own conditions and effects on top). The structural checks
(names, references, cycles, shapes) run here; the checks that need the dialogue's reachable states (a rule
that never matches, a reachable state with no allowed action) run in `hmarl.domain.analysis`.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hmarl.domain.conditions import ALWAYS, Condition, parse_condition, value_text
from hmarl.domain.spec import (
    NO_EFFECT,
    Domain,
    Effect,
    EnvironmentBinding,
    NonverbalAction,
    RewardEvent,
    RewardSpec,
    Rule,
    Subtask,
    Transition,
    UserInitiative,
    Variable,
    VerbalAction,
)
from hmarl.reader import Mistakes, Reader, shown
from hmarl.yamlio import load_yaml

_TOP_KEYS = {"domain", "description", "variables", "verbal_actions", "nonverbal_actions", "nonverbal_groups",
             "no_gesture", "user_acts", "user_initiatives", "confidence", "subtasks", "transitions", "reward",
             "environment", "extends", "seen_gesture", "acknowledgements", "lengths", "length"}  # fmt: skip
_REQUIRED = ("domain", "variables", "verbal_actions", "nonverbal_actions", "subtasks", "reward")
_ACTION_NAME = re.compile(r"^(?P<act>[A-Za-z][A-Za-z0-9_]*)(?:\((?P<param>[A-Za-z][A-Za-z0-9_]*)\))?$")


class _Reader(Reader):
    """The file's checks (`hmarl.reader.Reader`), with the names seen so far, so that conditions and effects
    can be read against the variables declared above them."""

    def __init__(self, file: str) -> None:
        super().__init__(file)
        self.variable_index: dict[str, int] = {}
        self.values: list[tuple[str, ...]] = []
        self.names: list[str] = []
        self.hidden: set[int] = set()

    def condition(self, raw: Any, key: str) -> Condition:
        return parse_condition(
            raw, file=self.file, key=key, variable_index=self.variable_index, values=self.values
        )

    def assignment(self, raw: Any, key: str) -> tuple[tuple[int, int], ...]:
        pairs = []
        for name, value in self.mapping(raw, key).items():
            index = self.known(name, self.variable_index, f"{key}.{name}", "variable")
            text = value_text(value)
            if text not in self.values[index]:
                raise self.fail(
                    f"{key}.{name}", f"unknown value {text!r} (allowed: {', '.join(self.values[index])})"
                )
            pairs.append((index, self.values[index].index(text)))
        return tuple(pairs)

    def effect(self, raw: Any, key: str) -> Effect:
        """An effect is a mapping `{variable: value}` or a list of cases `{when: ..., set: {...}}`."""
        if raw is None:
            return NO_EFFECT
        if isinstance(raw, Mapping):
            return Effect(cases=((ALWAYS, self.assignment(raw, key)),))
        cases = []
        # A list may hold lists (YAML aliases of shared cases): they are spliced in place.
        flat: list[Any] = []
        for item in self.listing(raw, key):
            flat.extend(item if isinstance(item, list) else [item])
        for number, case in enumerate(flat):
            where = f"{key}[{number}]"
            case = self.mapping(case, where)
            self.keys(case, {"when", "set"}, where)
            if "set" not in case:
                raise self.fail(where, "a case needs `set`")
            cases.append(
                (
                    self.condition(case.get("when"), f"{where}.when"),
                    self.assignment(case["set"], f"{where}.set"),
                )
            )
        return Effect(cases=tuple(cases))


_LOADED: dict[tuple[str, int, int, bool], Domain] = {}


def load_domain(path: str | Path, *, analyse: bool = True) -> Domain:
    """Load a domain file; with `analyse`, also check it against its reachable dialogue states.

    A `Domain` is immutable, so a file loaded once is not parsed and searched again while it (and the files it
    extends) are unchanged; the search's result is also kept on disk for the next process
    (`hmarl.domain.cache`).
    """
    file = str(path)
    known = _known(path, analyse)
    if known is not None:
        return known
    raw, sources = read_document(path)
    try:
        statuses = [Path(source).stat() for source in sources]
        key: tuple[Any, ...] | None = (
            tuple(str(Path(source).resolve()) for source in sources),
            tuple((status.st_mtime_ns, status.st_size) for status in statuses),
            analyse,
        )
    except OSError:
        key = None
    if key is not None and key in _LOADED:
        return _LOADED[key]
    domain = parse_domain(raw, file=file)
    if analyse and _explorable(domain):  # a domain whose dynamics are code has nothing to check it against
        from hmarl.domain import cache
        from hmarl.domain.analysis import analyse as run_analysis

        content = b"\0".join(Path(source).read_bytes() for source in sources)
        stats = cache.load(content)
        if stats is not None:
            domain.keep_search(stats)
        else:
            cache.store(content, run_analysis(domain))
    if key is not None:
        _LOADED[key] = domain
        _SOURCES[(str(Path(path).resolve()), analyse)] = key
    return domain


_SOURCES: dict[tuple[str, bool], tuple[Any, ...]] = {}
"""By a domain file loaded before, the key it was loaded under (its files, and their times and sizes then)."""


def _known(path: str | Path, analyse: bool) -> Domain | None:
    """The domain loaded before from `path`, if none of its files changed since: found without parsing them
    again (a YAML parse of the Quiz costs about as much as a hundred of its episodes)."""
    try:
        key = _SOURCES.get((str(Path(path).resolve()), analyse))
        if key is None:
            return None
        now = tuple((status.st_mtime_ns, status.st_size) for status in (Path(f).stat() for f in key[0]))
    except OSError:
        return None
    return _LOADED.get(key) if now == key[1] else None


def read_document(path: str | Path, *, seen: tuple[str, ...] = ()) -> tuple[Any, list[Path]]:
    """A domain file's document with what it `extends` laid under it (its own top-level keys replace the
    base's), and every file read, the file first."""
    raw = load_yaml(path)
    if not isinstance(raw, Mapping) or "extends" not in raw:
        return raw, [Path(path)]
    reader = Reader(str(path))
    base = Path(path).parent / reader.text(raw["extends"], "extends")
    resolved = str(base.resolve())
    if resolved in seen or resolved == str(Path(path).resolve()):
        raise reader.fail("extends", f"{raw['extends']!r} extends this file again (a cycle)")
    if not base.is_file():
        raise reader.fail("extends", f"no such domain file {raw['extends']!r}")
    under, sources = read_document(base, seen=(*seen, str(Path(path).resolve())))
    under = reader.mapping(under, "extends")
    own = {key: value for key, value in raw.items() if key != "extends"}
    return {**under, **own}, [Path(path), *sources]


def _explorable(domain: Domain) -> bool:
    from hmarl.domain.analysis import explorable

    return explorable(domain)


def parse_domain(raw: Any, *, file: str) -> Domain:
    """The domain a file's document describes. Every mistake is found before any is raised (one `DomainError`
    lists them all): the sections are read each on its own, and one that refers to a section with mistakes
    (the variables, the actions, the subtasks) is not read, as its errors would only repeat them."""
    reader = _Reader(file)
    top = reader.mapping(raw, "<document>")
    mistakes = Mistakes()
    with mistakes.part():  # keys starting with `x-` hold YAML anchors for reuse, as in other YAML formats
        reader.keys({k: v for k, v in top.items() if not str(k).startswith("x-")}, _TOP_KEYS, "")
    with mistakes.part():
        reader.required(top, _REQUIRED, "")
    mistakes.check()
    part: dict[str, Any] = {}

    def read(name: str, needs: tuple[str, ...], value: Callable[[], Any]) -> None:
        """`part[name] = value()`, its mistakes kept, if the parts it `needs` were read."""
        if all(need in part for need in needs):
            with mistakes.part():
                part[name] = value()

    read("name", (), lambda: reader.text(top["domain"], "domain"))
    top, seen_gesture = _with_seen_gesture(reader, top)
    read("variables", (), lambda: _variables(reader, top["variables"]))
    read("user_acts", (), lambda: _user_acts(reader, top.get("user_acts")))
    read(
        "acknowledgements",
        ("user_acts",),
        lambda: _acknowledgements(reader, top.get("acknowledgements"), part["user_acts"]),
    )
    read("gestures", (), lambda: _nonverbal_actions(reader, top["nonverbal_actions"]))
    read(
        "no_gesture",
        ("gestures",),
        lambda: _no_gesture(reader, top.get("no_gesture", "None"), part["gestures"][1]),
    )
    read(
        "groups", ("gestures",), lambda: _groups(reader, top.get("nonverbal_groups", {}), part["gestures"][1])
    )
    read(
        "verbal",
        ("variables", "user_acts"),
        lambda: _verbal_actions(reader, top["verbal_actions"], part["user_acts"]),
    )
    read(
        "initiatives",
        ("variables", "user_acts"),
        lambda: _initiatives(reader, top.get("user_initiatives", {}), part["user_acts"]),
    )
    read("confidence", ("variables",), lambda: _confidence(reader, top.get("confidence")))
    read("lengths", ("variables",), lambda: _lengths(reader, top.get("lengths"), part["variables"]))
    read(
        "length",
        ("lengths", "variables"),
        lambda: _length(reader, top.get("length"), part["lengths"], part["variables"]),
    )
    read("reward", ("variables",), lambda: _reward(reader, top["reward"]))
    read("environment", ("verbal",), lambda: _environment(reader, top.get("environment"), part["verbal"]))
    read(
        "subtasks",
        ("verbal", "gestures", "groups", "no_gesture"),
        lambda: _subtasks(
            reader,
            top["subtasks"],
            _Names(part["verbal"], part["gestures"][1], part["groups"], part["no_gesture"]),
        ),
    )
    parents: dict[int, tuple[int, ...]] = {}
    if "subtasks" in part:
        subtasks, _ = part["subtasks"]
        parents = {s.index: () for s in subtasks}
        for subtask in subtasks:
            for child in subtask.children:
                parents[child] = (*parents[child], subtask.index)
    read(
        "transitions",
        ("subtasks",),
        lambda: _transitions(reader, top.get("transitions", []), subtasks, parents),
    )
    mistakes.check()
    (nonverbal, _), (subtasks, root) = part["gestures"], part["subtasks"]
    domain = Domain(
        name=part["name"],
        file=file,
        variables=part["variables"],
        verbal=part["verbal"],
        nonverbal=nonverbal,
        nonverbal_groups=part["groups"],
        none_gesture=part["no_gesture"],
        user_acts=part["user_acts"],
        acknowledgements=part["acknowledgements"],
        user_initiatives=part["initiatives"],
        confidence_variable=part["confidence"],
        subtasks=subtasks,
        root=root,
        transitions=part["transitions"],
        reward=part["reward"],
        parents=parents,
        environment=part["environment"],
        gesture_variable=None if seen_gesture is None else reader.variable_index[seen_gesture],
        lengths={
            name: (index, len(part["variables"][index].values) - 1) for name, index in part["lengths"].items()
        },
    )
    return shortened(domain, part["length"])


def _lengths(reader: _Reader, raw: Any, variables: tuple[Variable, ...]) -> dict[str, int]:
    """The domain's lengths a study may shorten: name: a hidden variable that counts to its last value."""
    found: dict[str, int] = {}
    names = {v.name: i for i, v in enumerate(variables)}
    for name, variable in reader.mapping(raw or {}, "lengths").items():
        key = f"lengths.{name}"
        index = reader.known(value_text(variable), names, key, "variable")
        if not variables[index].hidden or len(variables[index].values) < 2:
            raise reader.fail(
                key, f"{variable!r} must be a hidden variable of two values or more (a counter)"
            )
        found[reader.text(name, key)] = index
    return found


def _length(
    reader: _Reader, raw: Any, lengths: Mapping[str, int], variables: tuple[Variable, ...]
) -> dict[int, int]:
    """The length a file sets (`length: {name: steps}`): each counter's new first value, so that `steps` of
    its steps are left before its last value."""
    starts: dict[int, int] = {}
    for name, steps in reader.mapping(raw or {}, "length").items():
        key = f"length.{name}"
        index = reader.known(str(name), lengths, key, "length (one of the domain's lengths)")
        most = len(variables[index].values) - 1
        if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= most:
            raise reader.fail(key, f"expected a whole number from 1 to {most}, got {shown(steps)}")
        starts[index] = most - steps
    return starts


def shortened(domain: Domain, starts: Mapping[int, int]) -> Domain:
    """`domain` with each counter of `starts` counting from a later value: its initial value and every
    effect that sets it to its first value set it to the new first value instead. Counters are hidden, so no
    subtask's state changes; only how many steps are left before their limit."""
    if not starts:
        return domain

    def effect(found: Effect) -> Effect:
        cases = tuple(
            (condition, tuple((i, starts[i] if i in starts and v == 0 else v) for i, v in assignment))
            for condition, assignment in found.cases
        )
        return Effect(cases)

    variables = tuple(
        dataclasses.replace(v, initial=starts[i]) if i in starts and v.initial == 0 else v
        for i, v in enumerate(domain.variables)
    )
    verbal = tuple(
        dataclasses.replace(
            a, effect=effect(a.effect), responses=tuple((act, effect(e)) for act, e in a.responses)
        )
        for a in domain.verbal
    )
    initiatives = tuple(dataclasses.replace(i, effect=effect(i.effect)) for i in domain.user_initiatives)
    lengths = {
        name: (index, len(domain.variables[index].values) - 1 - starts.get(index, 0))
        for name, (index, _) in domain.lengths.items()
    }
    return dataclasses.replace(
        domain,
        variables=variables,
        verbal=verbal,
        user_initiatives=initiatives,
        lengths=lengths,
        shortened=any(start > 0 for start in starts.values()),
    )


def _user_acts(reader: _Reader, raw: Any) -> dict[str, str]:
    return {
        reader.text(act, f"user_acts.{act}"): str(text)
        for act, text in reader.mapping(raw or {}, "user_acts").items()
    }


def _acknowledgements(reader: _Reader, raw: Any, acts: Mapping[str, str]) -> tuple[str, ...]:
    """The user acts that only acknowledge what the robot said: `ack` if the domain has one, unless told."""
    if raw is None:
        return ("ack",) if "ack" in acts else ()
    found = tuple(
        reader.text(act, f"acknowledgements[{i}]")
        for i, act in enumerate(reader.listing(raw, "acknowledgements"))
    )
    for i, act in enumerate(found):
        if act not in acts:
            raise reader.fail(f"acknowledgements[{i}]", f"{act!r} is not one of the user_acts")
    return found


def _no_gesture(reader: _Reader, raw: Any, gesture_index: Mapping[str, int]) -> int:
    return reader.known(value_text(raw), gesture_index, "no_gesture", "non-verbal action")


def _with_seen_gesture(reader: _Reader, top: Mapping[Any, Any]) -> tuple[Mapping[Any, Any], str | None]:
    """`seen_gesture: {variable: NAME, seen_by: all | [subtask, ...]}`: a variable NAME that holds the user's
    last recognised gesture (its values the non-verbal actions, at first the no-gesture), added to the
    document's variables and to the listed subtasks' views."""
    raw = top.get("seen_gesture")
    if raw is None:
        return top, None
    spec = reader.mapping(raw, "seen_gesture")
    reader.keys(spec, ("variable", "seen_by"), "seen_gesture")
    reader.required(spec, ("variable", "seen_by"), "seen_gesture")
    name = reader.text(spec["variable"], "seen_gesture.variable")
    variables = dict(reader.mapping(top["variables"], "variables"))
    if name in variables:
        raise reader.fail("seen_gesture.variable", f"{name!r} is a variable of the file already")
    gestures = [value_text(g) for g in reader.mapping(top["nonverbal_actions"], "nonverbal_actions")]
    no_gesture = value_text(top.get("no_gesture", "None"))
    variables[name] = {"values": gestures, "initial": no_gesture}
    subtasks = dict(reader.mapping(top["subtasks"], "subtasks"))
    seen_by = spec["seen_by"]
    names = (
        list(subtasks)
        if seen_by == "all"
        else [value_text(n) for n in reader.listing(seen_by, "seen_gesture.seen_by")]
    )
    for subtask in names:
        reader.known(subtask, subtasks, "seen_gesture.seen_by", "subtask")
        own = dict(reader.mapping(subtasks[subtask], f"subtasks.{subtask}"))
        own["variables"] = [*reader.listing(own.get("variables"), f"subtasks.{subtask}.variables"), name]
        subtasks[subtask] = own
    return {**top, "variables": variables, "subtasks": subtasks}, name


def _variables(reader: _Reader, raw: Any) -> tuple[Variable, ...]:
    variables: list[Variable] = []
    mistakes = Mistakes()
    for name, spec in reader.mapping(raw, "variables").items():
        with mistakes.part():
            key = f"variables.{name}"
            name = reader.text(name, key)
            hidden = False
            initial_raw: Any = None
            if isinstance(spec, Mapping):
                reader.keys(spec, {"values", "initial", "hidden"}, key)
                hidden = bool(spec.get("hidden", False))
                initial_raw = spec.get("initial")
                spec = spec.get("values")
            listed = [value_text(v) for v in reader.listing(spec, key)]
            if not listed:
                raise reader.fail(key, "a variable needs at least one value")
            seen: set[str] = set()
            for value in listed:
                if value in seen:
                    raise reader.fail(key, f"duplicate value {value!r}")
                seen.add(value)
            initial = 0
            if initial_raw is not None:
                text = value_text(initial_raw)
                if text not in listed:
                    raise reader.fail(
                        f"{key}.initial", f"unknown value {text!r} (allowed: {', '.join(listed)})"
                    )
                initial = listed.index(text)
            if hidden:
                reader.hidden.add(len(variables))
            reader.variable_index[name] = len(variables)
            reader.names.append(name)
            reader.values.append(tuple(listed))
            variables.append(Variable(name=name, values=tuple(listed), initial=initial, hidden=hidden))
    mistakes.check()
    return tuple(variables)


def _verbal_actions(reader: _Reader, raw: Any, user_acts: Mapping[str, str]) -> tuple[VerbalAction, ...]:
    actions: list[VerbalAction] = []
    mistakes = Mistakes()
    for name, spec in reader.mapping(raw, "verbal_actions").items():
        with mistakes.part():
            key = f"verbal_actions.{name}"
            match = _ACTION_NAME.match(str(name))
            if match is None:
                raise reader.fail(key, f"an action is named `Act` or `Act(Parameter)`, got {name!r}")
            spec = reader.mapping(spec if spec is not None else {}, key)
            reader.keys(spec, {"say", "effects", "responses"}, key)
            responses = []
            for act, effect in reader.mapping(spec.get("responses") or {}, f"{key}.responses").items():
                act = value_text(act)
                reader.known(act, user_acts, f"{key}.responses.{act}", "user act")
                responses.append((act, reader.effect(effect, f"{key}.responses.{act}")))
            actions.append(
                VerbalAction(
                    name=str(name),
                    speech_act=match["act"],
                    parameter=match["param"] or "",
                    utterance=str(spec.get("say", name)),
                    effect=reader.effect(spec.get("effects"), f"{key}.effects"),
                    responses=tuple(responses),
                )
            )
    mistakes.check()
    return tuple(actions)


def _nonverbal_actions(reader: _Reader, raw: Any) -> tuple[tuple[NonverbalAction, ...], dict[str, int]]:
    actions: list[NonverbalAction] = []
    index: dict[str, int] = {}
    for name, description in reader.mapping(raw, "nonverbal_actions").items():
        name = value_text(name)
        index[name] = len(actions)
        actions.append(NonverbalAction(name=name, description=str(description or name)))
    if not actions:
        raise reader.fail(
            "nonverbal_actions", "at least one non-verbal action (the no-gesture one) is needed"
        )
    return tuple(actions), index


def _groups(reader: _Reader, raw: Any, gesture_index: Mapping[str, int]) -> dict[str, tuple[int, ...]]:
    groups: dict[str, tuple[int, ...]] = {}
    for name, members in reader.mapping(raw or {}, "nonverbal_groups").items():
        key = f"nonverbal_groups.{name}"
        if name in gesture_index:
            raise reader.fail(
                key, f"duplicate name {name!r}: a group may not share a non-verbal action's name"
            )
        chosen = []
        for member in reader.listing(members, key):
            chosen.append(reader.known(value_text(member), gesture_index, key, "non-verbal action"))
        groups[name] = tuple(chosen)
    return groups


def _initiatives(reader: _Reader, raw: Any, user_acts: Mapping[str, str]) -> tuple[UserInitiative, ...]:
    initiatives = []
    for act, spec in reader.mapping(raw or {}, "user_initiatives").items():
        act = value_text(act)
        key = f"user_initiatives.{act}"
        reader.known(act, user_acts, key, "user act")
        spec = reader.mapping(spec, key)
        reader.keys(spec, {"when", "effects"}, key)
        initiatives.append(
            UserInitiative(
                act=act,
                when=reader.condition(spec.get("when"), f"{key}.when"),
                effect=reader.effect(spec.get("effects"), f"{key}.effects"),
            )
        )
    return tuple(initiatives)


def _confidence(reader: _Reader, raw: Any) -> int | None:
    """The variable that holds the discretised recognition confidence: `null` then numbers in (0, 1]."""
    if raw is None:
        return None
    name = reader.text(raw, "confidence")
    index = reader.known(name, reader.variable_index, "confidence", "variable")
    for value in reader.values[index][1:]:
        try:
            number = float(value)
        except ValueError:
            number = -1.0
        if not 0.0 < number <= 1.0:
            raise reader.fail(
                f"variables.{name}", f"a confidence value must be a number in (0, 1], got {value!r}"
            )
    return index


def _names(reader: _Reader, raw: Any, key: str, known: Mapping[str, int], what: str) -> tuple[int, ...]:
    chosen: list[int] = []
    for name in reader.listing(raw, key):
        name = value_text(name)
        number = reader.known(name, known, key, what)
        if number in chosen:
            raise reader.fail(key, f"duplicate {what} {name!r}")
        chosen.append(number)
    return tuple(chosen)


def _gestures(
    reader: _Reader,
    raw: Any,
    key: str,
    gesture_index: Mapping[str, int],
    groups: Mapping[str, tuple[int, ...]],
) -> tuple[int, ...]:
    """Non-verbal actions named one by one or by group, in order, without repeats."""
    chosen: list[int] = []
    for name in reader.listing(raw, key):
        name = value_text(name)
        if name in groups:
            members = groups[name]
        elif name in gesture_index:
            members = (gesture_index[name],)
        else:
            raise reader.fail(key, f"unknown non-verbal action or group {name!r}")
        chosen.extend(m for m in members if m not in chosen)
    return tuple(chosen)


@dataclass(frozen=True)
class _Names:
    """What a subtask's lists may name: the verbal actions, gestures and groups, and the other subtasks."""

    verbal: tuple[VerbalAction, ...]
    gestures: Mapping[str, int]
    groups: Mapping[str, tuple[int, ...]]
    no_gesture: int
    subtasks: tuple[str, ...] = ()
    verbal_index: dict[str, int] = field(init=False)
    subtask_index: dict[str, int] = field(init=False)
    """Each verbal action's and subtask's number by name, made once (every subtask and constraint reads them).
    """

    def __post_init__(self) -> None:
        object.__setattr__(self, "verbal_index", {a.name: n for n, a in enumerate(self.verbal)})
        object.__setattr__(self, "subtask_index", {name: n for n, name in enumerate(self.subtasks)})


_SUBTASK_KEYS = ("id", "description", "variables", "verbal", "nonverbal", "children", "terminal",
                 "constraints")  # fmt: skip


def _subtasks(reader: _Reader, raw: Any, names: _Names) -> tuple[tuple[Subtask, ...], int]:
    specs = reader.mapping(raw, "subtasks")
    if not specs:
        raise reader.fail("subtasks", "at least one subtask is needed")
    names = dataclasses.replace(names, subtasks=tuple(str(name) for name in specs))
    ids: dict[tuple[int, int], str] = {}
    subtasks = []
    mistakes = Mistakes()
    for number, spec in enumerate(specs.values()):
        with mistakes.part():
            subtasks.append(_subtask(reader, number, spec, names, ids))
    mistakes.check()
    _check_acyclic(reader, subtasks)
    roots = [s for s in subtasks if not any(s.index in other.children for other in subtasks)]
    if len(roots) != 1:
        raise reader.fail("subtasks", f"exactly one root subtask is needed, found {[s.name for s in roots]}")
    return tuple(subtasks), roots[0].index


def _subtask(
    reader: _Reader, number: int, raw: Any, names: _Names, ids: dict[tuple[int, int], str]
) -> Subtask:
    """Subtask `number` of the file; `ids` holds the ids of those read before it."""
    name = names.subtasks[number]
    key = f"subtasks.{name}"
    spec = reader.mapping(raw, key)
    reader.keys(spec, _SUBTASK_KEYS, key)
    reader.required(spec, [k for k in _SUBTASK_KEYS if k not in ("description", "children")], key)
    level_position = spec["id"]
    if (
        not isinstance(level_position, list)
        or len(level_position) != 2
        or not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in level_position)
    ):
        raise reader.fail(
            f"{key}.id", f"expected [level, index] of two whole numbers, got {shown(level_position)}"
        )
    subtask_id = (level_position[0], level_position[1])
    if subtask_id in ids:
        raise reader.fail(f"{key}.id", f"duplicate id {list(subtask_id)} (also {ids[subtask_id]})")
    ids[subtask_id] = name
    seen = _names(reader, spec["variables"], f"{key}.variables", reader.variable_index, "variable")
    for index in seen:
        if index in reader.hidden:
            raise reader.fail(
                f"{key}.variables", f"{reader.names[index]!r} is hidden: no subtask may observe it"
            )
    own = (
        _names(reader, spec["verbal"], f"{key}.verbal", names.verbal_index, "verbal action"),
        _gestures(reader, spec["nonverbal"], f"{key}.nonverbal", names.gestures, names.groups),
        _names(reader, spec.get("children") or [], f"{key}.children", names.subtask_index, "subtask"),
    )
    verbal, nonverbal, children = own
    if number in children:
        raise reader.fail(f"{key}.children", f"a subtask cannot be its own child ({name!r})")
    if children and names.no_gesture not in nonverbal:
        raise reader.fail(f"{key}.nonverbal", "a subtask with children must allow the no-gesture action")
    terminal = reader.condition(spec["terminal"], f"{key}.terminal")
    _only_seen(reader, terminal, seen, f"{key}.terminal")
    rules = []
    mistakes = Mistakes()
    for rule_number, rule in enumerate(reader.listing(spec["constraints"], f"{key}.constraints")):
        with mistakes.part():
            rules.append(_rule(reader, rule, f"{key}.constraints[{rule_number}]", name, seen, own, names))
    mistakes.check()
    return Subtask(
        index=number,
        level=subtask_id[0],
        position=subtask_id[1],
        name=name,
        variables=seen,
        verbal=verbal,
        nonverbal=nonverbal,
        children=children,
        terminal=terminal,
        rules=tuple(rules),
        none_slot=nonverbal.index(names.no_gesture) if names.no_gesture in nonverbal else -1,
    )


def _rule(
    reader: _Reader,
    raw: Any,
    key: str,
    subtask: str,
    seen: tuple[int, ...],
    own: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]],
    names: _Names,
) -> Rule:
    """One constraint of L(i,j): where it holds (`when`), the verbal actions, gestures and children it allows,
    each one of the subtask's `own` (verbal, non-verbal, children); the gesture by default the no-gesture."""
    spec = reader.mapping(raw, key)
    reader.keys(spec, {"when", "verbal", "nonverbal", "children"}, key)
    when = reader.condition(spec.get("when"), f"{key}.when")
    _only_seen(reader, when, seen, f"{key}.when")
    verbal = _names(reader, spec.get("verbal") or [], f"{key}.verbal", names.verbal_index, "verbal action")
    nonverbal = (
        _gestures(reader, spec["nonverbal"], f"{key}.nonverbal", names.gestures, names.groups)
        if "nonverbal" in spec
        else (names.no_gesture,)
    )
    children = _names(reader, spec.get("children") or [], f"{key}.children", names.subtask_index, "subtask")
    outside: tuple[Callable[[int], str], ...] = (
        lambda v: f"{names.verbal[v].name!r} is not among {subtask}'s verbal actions",
        lambda nv: f"non-verbal action {nv} is not among {subtask}'s",
        lambda c: f"{names.subtasks[c]!r} is not a child of {subtask}",
    )
    allowed = (verbal, nonverbal, children)
    for part, picked, mine, unknown in zip(
        ("verbal", "nonverbal", "children"), allowed, own, outside, strict=True
    ):
        for number in picked:
            if number not in mine:
                raise reader.fail(f"{key}.{part}", unknown(number))
    if not verbal and not children:
        raise reader.fail(key, "a constraint must allow at least one verbal action or child")
    return Rule(
        when=when,
        verbal=tuple(own[0].index(v) for v in verbal),
        nonverbal=tuple(own[1].index(nv) for nv in nonverbal),
        children=tuple(own[2].index(c) for c in children),
        key=key,
    )


def _only_seen(reader: _Reader, condition: Condition, seen: tuple[int, ...], key: str) -> None:
    """A subtask decides on its own state: its conditions may test only the variables it sees."""
    for index in condition.variables:
        if index not in seen:
            raise reader.fail(f"{key}.{reader.names[index]}", "the subtask does not see this variable")


def _check_acyclic(reader: _Reader, subtasks: list[Subtask]) -> None:
    done: set[int] = set()

    def visit(index: int, path: list[int]) -> None:
        for child in subtasks[index].children:
            if child in path or child == index:
                cycle = [*path[path.index(child) :], index, child] if child in path else [index, child]
                names = " -> ".join(subtasks[i].name for i in cycle)
                raise reader.fail(
                    f"subtasks.{subtasks[index].name}.children", f"a cycle of children: {names}"
                )
            if child not in done:
                visit(child, [*path, index])
        done.add(index)

    for subtask in subtasks:
        if subtask.index not in done:
            visit(subtask.index, [])


def _transitions(
    reader: _Reader, raw: Any, subtasks: tuple[Subtask, ...], parents: Mapping[int, tuple[int, ...]]
) -> tuple[Transition, ...]:
    index = {s.name: s.index for s in subtasks}
    transitions: list[Transition] = []
    mistakes = Mistakes()
    for number, spec in enumerate(reader.listing(raw or [], "transitions")):
        with mistakes.part():
            key = f"transitions[{number}]"
            spec = reader.mapping(spec, key)
            reader.keys(spec, {"name", "from", "when", "to"}, key)
            reader.required(spec, ("name", "from", "when", "to"), key)
            name = reader.text(spec["name"], f"{key}.name")
            if any(t.name == name for t in transitions):
                raise reader.fail(f"{key}.name", f"duplicate transition name {name!r}")
            sources = _names(reader, spec["from"], f"{key}.from", index, "subtask")
            target_name = value_text(spec["to"])
            target = reader.known(target_name, index, f"{key}.to", "subtask")
            for source in sources:
                above = _ancestors(source, parents)
                if target not in above and not any(target in subtasks[a].children for a in above):
                    below = subtasks[source].name
                    message = f"{target_name!r} is neither an ancestor of {below!r} nor a child of one"
                    raise reader.fail(f"{key}.to", message)
            when = reader.condition(spec["when"], f"{key}.when")
            transitions.append(Transition(name=name, sources=frozenset(sources), when=when, target=target))
    mistakes.check()
    return tuple(transitions)


def _ancestors(index: int, parents: Mapping[int, tuple[int, ...]]) -> set[int]:
    """The subtask itself and every subtask above it on some path to the root."""
    found = {index}
    frontier = [index]
    while frontier:
        for parent in parents[frontier.pop()]:
            if parent not in found:
                found.add(parent)
                frontier.append(parent)
    return found


def _environment(reader: _Reader, raw: Any, verbal: tuple[VerbalAction, ...]) -> EnvironmentBinding | None:
    if raw is None:
        return None
    spec = reader.mapping(raw, "environment")
    reader.keys(spec, {"gymnasium", "observation", "actions"}, "environment")
    reader.required(spec, ("gymnasium", "observation", "actions"), "environment")
    observation = _names(
        reader, spec["observation"], "environment.observation", reader.variable_index, "variable"
    )
    actions = reader.mapping(spec["actions"], "environment.actions")
    mapped = []
    for action in verbal:
        number = actions.get(action.name)
        if isinstance(number, bool) or not isinstance(number, int) or number < 0:
            raise reader.fail(
                f"environment.actions.{action.name}",
                f"expected the environment's action number, got {number!r}",
            )
        mapped.append(number)
    for name in actions:
        reader.known(name, {a.name: a for a in verbal}, f"environment.actions.{name}", "verbal action")
    return EnvironmentBinding(
        gymnasium_id=reader.text(spec["gymnasium"], "environment.gymnasium"),
        observation=observation,
        actions=tuple(mapped),
    )


def _reward(reader: _Reader, raw: Any) -> RewardSpec:
    spec = reader.mapping(raw, "reward")
    reader.keys(spec, {"events", "terminal", "repeated_state", "imitation", "source"}, "reward")
    source = spec.get("source", "domain")
    if source not in ("domain", "environment"):
        raise reader.fail("reward.source", f"expected `domain` or `environment`, got {source!r}")
    events = []
    for name, event in reader.mapping(spec.get("events") or {}, "reward.events").items():
        key = f"reward.events.{name}"
        event = reader.mapping(event, key)
        reader.keys(event, {"value", "entering"}, key)
        if "value" not in event or "entering" not in event:
            raise reader.fail(key, "an event needs `value` and `entering`")
        events.append(
            RewardEvent(
                name=str(name),
                value=reader.number(event["value"], f"{key}.value"),
                entering=reader.condition(event["entering"], f"{key}.entering"),
            )
        )
    terminal = spec.get("terminal", 0.0)
    terminal_when = None
    if isinstance(terminal, Mapping):
        reader.keys(terminal, {"value", "entering"}, "reward.terminal")
        if "value" not in terminal or "entering" not in terminal:
            raise reader.fail(
                "reward.terminal", "a terminal reward given as a mapping needs `value` and `entering`"
            )
        terminal_when = reader.condition(terminal["entering"], "reward.terminal.entering")
        terminal = terminal["value"]
    return RewardSpec(
        events=tuple(events),
        terminal=reader.number(terminal, "reward.terminal"),
        terminal_when=terminal_when,
        repeated_state=reader.number(spec.get("repeated_state", 0.0), "reward.repeated_state"),
        imitation=reader.number(spec.get("imitation", 0.0), "reward.imitation"),
        from_environment=source == "environment",
    )
