"""The paper's baselines (section 4): the same learner with its non-verbal slot fixed.

- verbal-only: the robot never gestures (the non-verbal slot is always the no-gesture action);
- hand-coded non-verbal: each verbal action comes with one gesture from a mapping in a config file, e.g.
  Salutation(Greeting) -> Hello, Feedback(CorrectAnswer) -> NodYes.

A restriction narrows the joint actions the constraints allow to one gesture per verbal action: the fixed one
if the constraints allow it with that verbal action in that state, else no gesture if allowed, else the first
allowed gesture. Children (always paired with no gesture) pass unchanged.

The myopic imitation oracle and the population-fixed gestures, which ask a simulated user what it would do,
are built above the environments, with the restriction an experiment names (`hmarl.runs.restrictions`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask
from hmarl.errors import combine
from hmarl.reader import Reader
from hmarl.yamlio import load_yaml


class Restriction(Protocol):
    """What the executor asks of a baseline: the joint actions it keeps of those the constraints allow."""

    @property
    def name(self) -> str: ...

    def restrict_actions(self, subtask: Subtask, allowed: AllowedActions) -> AllowedActions: ...


def allowed_under(
    subtask: Subtask, state: tuple[int, ...], restriction: Restriction | None
) -> AllowedActions:
    """What `subtask` may do in the full `state`: what its constraints allow, narrowed by `restriction` (None:
    a learner that chooses its gestures)."""
    allowed = subtask.allowed_actions(state)
    return allowed if restriction is None else restriction.restrict_actions(subtask, allowed)


def _kept(
    subtask: Subtask, allowed: tuple[JointAction, ...], choose: Any, none_gesture: int
) -> tuple[JointAction, ...]:
    """One joint action per verbal slot of `allowed`: the gesture `choose(verbal, gestures)` names if not None
    and allowed, else no gesture if allowed, else the first allowed one; children pass unchanged."""
    by_verbal: dict[int, list[int]] = {}
    for verbal_slot, nonverbal_slot in allowed:
        by_verbal.setdefault(verbal_slot, []).append(nonverbal_slot)
    kept: list[JointAction] = []
    for verbal_slot, slots in by_verbal.items():
        if verbal_slot >= len(subtask.verbal):
            kept.append((verbal_slot, subtask.none_slot))
            continue
        gestures = [subtask.nonverbal[s] for s in slots]
        wanted = choose(subtask.verbal[verbal_slot], gestures)
        for choice in (wanted, none_gesture):
            if choice in gestures:
                kept.append((verbal_slot, slots[gestures.index(choice)]))
                break
        else:
            kept.append((verbal_slot, slots[0]))
    return tuple(kept)


@dataclass(frozen=True)
class GestureRestriction:
    """The non-verbal slot fixed per verbal action: `gestures[v]` is verbal action v's gesture (global
    indices)."""

    name: str
    gestures: tuple[int, ...]
    none_gesture: int
    _cache: dict[AllowedActions, AllowedActions] = field(default_factory=dict, compare=False, repr=False)

    def restrict_actions(self, subtask: Subtask, allowed: AllowedActions) -> AllowedActions:
        """`restrict` on a cached allowed set, itself cached (the constraints' sets are built once each)."""
        restricted = self._cache.get(allowed)
        if restricted is None:
            restricted = AllowedActions.build(self.restrict(subtask, allowed.pairs), subtask.joint_shape)
            self._cache[allowed] = restricted
        return restricted

    def restrict(self, subtask: Subtask, allowed: tuple[JointAction, ...]) -> tuple[JointAction, ...]:
        return _kept(subtask, allowed, lambda verbal, _: self.gestures[verbal], self.none_gesture)


def verbal_only(domain: Domain) -> GestureRestriction:
    return GestureRestriction("verbal_only", (domain.none_gesture,) * len(domain.verbal), domain.none_gesture)


def gesture_file(domain: Domain, path: str | Path) -> tuple[int, ...]:
    """A gesture file `{gestures: {VerbalAction: Gesture, ...}}`, one gesture for every verbal action of the
    domain: the hand-coded baseline's, and the users' intuitive conventions of a simulator file. Every
    mistake in it is reported in one error, each naming its key."""
    reader = Reader(str(path))
    raw = reader.mapping(load_yaml(path), "<document>")
    reader.keys(raw, ("gestures",), "")
    mapping = reader.mapping(raw.get("gestures"), "gestures")
    gesture_index = {g.name: i for i, g in enumerate(domain.nonverbal)}
    verbal_names = {a.name for a in domain.verbal}
    mistakes = [
        reader.fail(f"gestures.{name}", f"unknown verbal action {name!r}")
        for name in mapping
        if name not in verbal_names
    ]
    gestures = []
    for action in domain.verbal:
        name = str(mapping.get(action.name))
        if action.name not in mapping:
            mistakes.append(
                reader.fail(f"gestures.{action.name}", "missing: the mapping must cover every verbal action")
            )
        elif name not in gesture_index:
            mistakes.append(reader.fail(f"gestures.{action.name}", f"unknown non-verbal action {name!r}"))
        else:
            gestures.append(gesture_index[name])
    if mistakes:
        raise combine(mistakes)
    return tuple(gestures)


def handcoded(domain: Domain, path: str | Path) -> GestureRestriction:
    """The hand-coded baseline of a gesture file (`gesture_file`)."""
    return GestureRestriction("handcoded", gesture_file(domain, path), domain.none_gesture)
