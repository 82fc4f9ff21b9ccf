"""The dialogue states a domain can reach, and what its constraints allow in them.

A breadth-first search over (call stack, state) from the initial state: in the active subtask, every allowed
verbal action or child (gestures do not change the dialogue state), then every user turn that can follow it:
each response the action expects, any other act (understood as nothing), and each user initiative that may
come. A response records its recognition confidence, so every confidence value is a possible outcome.

The search follows the dynamics written in the file. A domain whose every action, reply and initiative leaves
the state as it is (its dynamics live in code, as in the test hierarchies driven by an environment of their
own) cannot be explored: `analyse` says so, and `indexed_states` falls back on each subtask's projected
product space.

This yields the figures of section 3 (the propositional state-action space, ~10^12 for the Quiz, against the
constrained one, ~10^4) and the checks that need reachability: a reachable state of a subtask where nothing
is allowed, a child allowed where it has already ended, a constraint that matches no reachable state.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from collections.abc import Callable, Iterator, Sequence

from hmarl.domain import dynamics
from hmarl.domain.binding import BoundModel
from hmarl.domain.conditions import Condition, State
from hmarl.domain.hierarchy import Stack, settle
from hmarl.domain.spec import Domain, DomainStats, Effect
from hmarl.errors import DomainError


def exchange_outcomes(
    domain: Domain, state: State, verbal: int, levels: Sequence[int], gestures: Sequence[int] = ()
) -> list[State]:
    """Every state one exchange can lead to from `state` under a verbal action: each reply that matters
    (`hmarl.domain.dynamics`), understood with each recordable confidence value of `levels`, then, in a domain
    with a `seen_gesture` variable, with each recognised gesture of `gestures`."""
    after = dynamics.after_action(domain, state, verbal)
    outcomes = []
    for act in dynamics.replies_that_matter(domain, after, verbal):
        if act is dynamics.ANY_OTHER_REPLY:
            outcomes.append(after)
            continue
        recordable: Sequence[int | None] = levels or [None]
        for level in recordable:
            outcomes.append(dynamics.understood(domain, after, verbal, act, level))
    if domain.gesture_variable is None:
        return outcomes
    return [dynamics.seen(domain, outcome, gesture) for outcome in outcomes for gesture in gestures]


def confidence_classes(domain: Domain) -> list[list[int]]:
    """The recordable confidence values, grouped so that no condition of the domain tells a group apart.

    A value that is the initial one or that some effect assigns stays alone. Every member of a group leads to
    the same dialogue as the others, so the search follows one member and counts the group's size.
    """
    index = domain.confidence_variable
    if index is None:
        return []
    return _classes(domain, index, range(1, len(domain.variables[index].values)))


def gesture_classes(domain: Domain) -> list[list[int]]:
    """The gestures the `seen_gesture` variable can record (every one: a recognition error can make any),
    grouped as `confidence_classes` groups confidences: the search follows one of a group and counts the
    group's size."""
    index = domain.gesture_variable
    if index is None:
        return []
    return _classes(domain, index, range(len(domain.variables[index].values)))


def _classes(domain: Domain, index: int, recordable: Sequence[int]) -> list[list[int]]:
    variable = domain.variables[index]
    signature: dict[int, list[bool]] = {value: [] for value in recordable}
    alone = {variable.initial}
    for condition in _conditions(domain):
        for tested, allowed in condition.all_tests():
            if tested == index:
                for value, marks in signature.items():
                    marks.append(value in allowed)
    for effect in _effects(domain):
        for _, assignment in effect.cases:
            alone.update(value for tested, value in assignment if tested == index)
    groups: dict[tuple[bool, ...] | int, list[int]] = {}
    for value, marks in signature.items():
        groups.setdefault(value if value in alone else tuple(marks), []).append(value)
    return list(groups.values())


def _effects(domain: Domain) -> Iterator[Effect]:
    for action in domain.verbal:
        yield action.effect
        yield from (effect for _, effect in action.responses)
    yield from (initiative.effect for initiative in domain.user_initiatives)


def _conditions(domain: Domain) -> Iterator[Condition]:
    for effect in _effects(domain):
        yield from (condition for condition, _ in effect.cases)
    for subtask in domain.subtasks:
        yield subtask.terminal
        yield from (rule.when for rule in subtask.rules)
    yield from (transition.when for transition in domain.transitions)
    yield from (initiative.when for initiative in domain.user_initiatives)
    yield from (event.entering for event in domain.reward.events)


PRODUCT_LIMIT = 10**6
"""The most projected states `indexed_states` enumerates per subtask for a domain the search cannot explore.
"""


def explorable(domain: Domain) -> bool:
    """Whether the search can follow the domain's dialogue: it is bound to an environment whose model it asks,
    or some verbal action, reply or user initiative of the file changes the state."""
    if domain.environment is not None:
        return True
    return any(assignment for effect in _effects(domain) for _, assignment in effect.cases)


PROGRESS_EVERY = 10_000
"""States taken from the search's queue between two calls of `analyse`'s `progress`."""


def analyse(domain: Domain, *, progress: Callable[[int, int], None] | None = None) -> DomainStats:
    """Search the reachable states, raise `DomainError` on what the constraints get wrong, and count;
    `progress(visited, waiting)` is told how far the search is every `PROGRESS_EVERY` states."""
    if domain.searched is not None:
        return domain.searched
    if not explorable(domain):
        raise DomainError(
            domain.file,
            "verbal_actions",
            "no action, reply or user initiative changes the state, so the reachability search cannot "
            "explore this domain (its dynamics are not in the file)",
        )
    grouped = _grouped(domain)
    levels = [group[0] for group in confidence_classes(domain)]
    gestures = [group[0] for group in gesture_classes(domain)]

    def multiplicity(variables: Sequence[int], state: State) -> int:
        times = 1
        for index, weight in grouped:
            if index in variables:
                times *= weight.get(state[index], 1)
        return times

    if domain.environment is not None:
        model = BoundModel(domain)
        starts = list(model.start_states)

        def primitive_outcomes(action: int, state: State) -> list[State]:
            return model.outcomes(state, action)
    else:
        starts = [domain.initial_state()]

        def primitive_outcomes(action: int, state: State) -> list[State]:
            return exchange_outcomes(domain, state, action, levels, gestures)

    seen: set[tuple[Stack, State]] = {((domain.root,), state) for state in starts}
    queue = deque(sorted(seen))
    projected: dict[int, set[State]] = {s.index: set() for s in domain.subtasks}
    stacked: dict[int, set[State]] = {s.index: set() for s in domain.subtasks}
    matched: set[str] = set()
    visited = 0
    while queue:
        stack, state = queue.popleft()
        visited += 1
        if progress is not None and visited % PROGRESS_EVERY == 0:
            progress(visited, len(queue))
        subtask = domain.subtasks[stack[-1]]
        projected[subtask.index].add(subtask.project(state))
        for below in stack[:-1]:
            stacked[below].add(domain.subtasks[below].project(state))
        allowed = subtask.allowed(state)
        if not allowed:
            raise DomainError(
                domain.file,
                f"subtasks.{subtask.name}.constraints",
                "no joint action is allowed in a reachable state: "
                + _shown(domain, subtask.variables, state),
            )
        for rule in subtask.rules:
            if rule.when.holds(state):
                matched.add(rule.key)
        successors: list[tuple[Stack, State]] = []
        for verbal_slot in sorted({v for v, _ in allowed}):
            child = subtask.slot_child(verbal_slot)
            if child is not None:
                if domain.subtasks[child].terminal.holds(state):
                    raise DomainError(
                        domain.file,
                        f"subtasks.{subtask.name}.constraints",
                        f"child {domain.subtasks[child].name!r} is allowed where it has already ended: "
                        f"{_shown(domain, subtask.variables, state)}",
                    )
                successors.append(((*stack, child), state))
                continue
            for outcome in primitive_outcomes(subtask.verbal[verbal_slot], state):
                change = settle(domain, stack, outcome)
                if change.stack:
                    successors.append((change.stack, outcome))
        for successor in successors:
            if successor not in seen:
                seen.add(successor)
                queue.append(successor)
    for subtask in domain.subtasks:
        for rule in subtask.rules:
            # a shortened domain keeps its base's rules, some for steps it no longer reaches
            if rule.key not in matched and not domain.shortened:
                raise DomainError(
                    domain.file, f"{rule.key}.when", f"matches no reachable state ({rule.when.text})"
                )
    per_subtask: dict[str, tuple[int, int]] = {}
    for subtask in domain.subtasks:
        count = pairs = 0
        for state in projected[subtask.index]:
            full = full_state(domain, subtask.variables, state)
            times = multiplicity(subtask.variables, full)
            count += times
            pairs += times * len(subtask.allowed(full))
        per_subtask[subtask.label] = (count, pairs)
    observed = [domain.variables[i] for i in domain.observed]
    propositional_states = math.prod(len(v.values) for v in observed)
    stats = DomainStats(
        variables=len(observed),
        verbal_actions=len(domain.verbal),
        nonverbal_actions=len(domain.nonverbal),
        subtasks=len(domain.subtasks),
        propositional_states=propositional_states,
        propositional_state_actions=propositional_states * len(domain.verbal) * len(domain.nonverbal),
        reachable_states=sum(
            multiplicity(range(len(domain.variables)), s) for s in {state for _, state in seen}
        ),
        constrained_states=sum(states for states, _ in per_subtask.values()),
        constrained_state_actions=sum(pairs for _, pairs in per_subtask.values()),
        per_subtask=per_subtask,
        states={s.name: frozenset(projected[s.index]) for s in domain.subtasks},
        stacked={s.name: frozenset(projected[s.index] | stacked[s.index]) for s in domain.subtasks},
    )
    domain.keep_search(stats)
    return stats


def reachable_states(domain: Domain) -> dict[str, tuple[State, ...]]:
    """Per subtask name, every projected state in which it can be on the call stack (so every state its values
    are asked for: where it chooses, and where it bootstraps on a running child), sorted; the search's states
    with each confidence value it followed for a whole group of equivalent values replaced by the group."""
    stats = analyse(domain)
    expansions = [
        (index, {group[0]: group for group in classes}) for index, classes in _variable_classes(domain)
    ]
    out: dict[str, tuple[State, ...]] = {}
    for subtask in domain.subtasks:
        states = stats.stacked[subtask.name]
        for index, groups in expansions:
            if index in subtask.variables:
                at = subtask.variables.index(index)
                states = frozenset(
                    (*state[:at], value, *state[at + 1 :])
                    for state in states
                    for value in groups.get(state[at], [state[at]])
                )
        out[subtask.name] = tuple(sorted(states))
    return out


def _variable_classes(domain: Domain) -> list[tuple[int, list[list[int]]]]:
    """The grouped variables (the confidence, the seen gesture) with their groups of values."""
    pairs = (
        (domain.confidence_variable, confidence_classes(domain)),
        (domain.gesture_variable, gesture_classes(domain)),
    )
    return [(index, classes) for index, classes in pairs if index is not None]


def _grouped(domain: Domain) -> list[tuple[int, dict[int, int]]]:
    """Per grouped variable, how many values each value the search follows stands for."""
    return [
        (index, {group[0]: len(group) for group in classes}) for index, classes in _variable_classes(domain)
    ]


def indexed_states(domain: Domain) -> dict[str, tuple[State, ...]]:
    """Per subtask name, the projected states a learner indexes: the search's (`reachable_states`) where the
    domain can be explored; otherwise every combination of the subtask's variables' values, where there are at
    most `PRODUCT_LIMIT` of them, else a `DomainError` asking for the states to be given."""
    if explorable(domain):
        return reachable_states(domain)
    out: dict[str, tuple[State, ...]] = {}
    for subtask in domain.subtasks:
        sizes = [len(domain.variables[i].values) for i in subtask.variables]
        count = math.prod(sizes)
        if count > PRODUCT_LIMIT:
            raise DomainError(
                domain.file,
                f"subtasks.{subtask.name}.variables",
                f"{count} projected states, too many to index without the reachability search (which cannot "
                "explore this domain, its dynamics not being in the file): give the states to index, states=",
            )
        out[subtask.name] = tuple(itertools.product(*(range(size) for size in sizes)))
    return out


def full_state(domain: Domain, variables: tuple[int, ...], projected: State) -> State:
    """A full state carrying `projected` on `variables` (the rest at their initial values): enough to ask a
    subtask's constraints, which test only the variables it sees."""
    state = list(domain.initial_state())
    for index, value in zip(variables, projected, strict=True):
        state[index] = value
    return tuple(state)


def _shown(domain: Domain, variables: tuple[int, ...], state: State) -> str:
    return (
        "{"
        + ", ".join(f"{domain.variables[i].name}: {domain.variables[i].values[state[i]]}" for i in variables)
        + "}"
    )
