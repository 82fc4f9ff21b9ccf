"""The paper's baselines (section 4): the same learner with its non-verbal slot fixed.

- verbal-only: the robot never gestures (the non-verbal slot is always the no-gesture action);
- hand-coded non-verbal: each verbal action comes with one gesture from a mapping in a config file, e.g.
  Salutation(Greeting) -> Hello, Feedback(CorrectAnswer) -> NodYes.

A restriction narrows the joint actions the constraints allow to one gesture per verbal action: the fixed one
if the constraints allow it with that verbal action in that state, else no gesture if allowed, else the first
allowed gesture. Children (always paired with no gesture) pass unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask
from hmarl.reader import Reader
from hmarl.yamlio import load_yaml

if TYPE_CHECKING:
    from hmarl.config import ExperimentConfig


@dataclass(frozen=True)
class GestureRestriction:
    """The non-verbal slot fixed per verbal action: `gestures[v]` is verbal action v's gesture (global indices)."""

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
        by_verbal: dict[int, list[int]] = {}
        for verbal_slot, nonverbal_slot in allowed:
            by_verbal.setdefault(verbal_slot, []).append(nonverbal_slot)
        kept: list[JointAction] = []
        for verbal_slot, slots in by_verbal.items():
            if verbal_slot >= len(subtask.verbal):
                kept.append((verbal_slot, subtask.none_slot))
                continue
            wanted = self.gestures[subtask.verbal[verbal_slot]]
            gestures = [subtask.nonverbal[s] for s in slots]
            for choice in (wanted, self.none_gesture):
                if choice in gestures:
                    kept.append((verbal_slot, slots[gestures.index(choice)]))
                    break
            else:
                kept.append((verbal_slot, slots[0]))
        return tuple(kept)


def verbal_only(domain: Domain) -> GestureRestriction:
    return GestureRestriction("verbal_only", (domain.none_gesture,) * len(domain.verbal), domain.none_gesture)


def handcoded(domain: Domain, path: str | Path) -> GestureRestriction:
    """Load a mapping file `{gestures: {VerbalAction: Gesture, ...}}` that covers every verbal action."""
    reader = Reader(str(path))
    raw = reader.mapping(load_yaml(path), "<document>")
    reader.keys(raw, ("gestures",), "")
    mapping = reader.mapping(raw.get("gestures"), "gestures")
    gesture_index = {g.name: i for i, g in enumerate(domain.nonverbal)}
    verbal_names = {a.name for a in domain.verbal}
    for name in mapping:
        if name not in verbal_names:
            raise reader.fail(f"gestures.{name}", f"unknown verbal action {name!r}")
    gestures = []
    for action in domain.verbal:
        if action.name not in mapping:
            raise reader.fail(
                f"gestures.{action.name}", "missing: the mapping must cover every verbal action"
            )
        name = str(mapping[action.name])
        if name not in gesture_index:
            raise reader.fail(f"gestures.{action.name}", f"unknown non-verbal action {name!r}")
        gestures.append(gesture_index[name])
    return GestureRestriction("handcoded", tuple(gestures), domain.none_gesture)


def make_restriction(config: ExperimentConfig, domain: Domain) -> GestureRestriction | None:
    """The gesture restriction of the experiment's `agent.nonverbal` (None: the joint learner's, none)."""
    if config.agent.nonverbal == "verbal_only":
        return verbal_only(domain)
    if config.agent.nonverbal == "handcoded":
        assert config.agent.handcoded is not None
        return handcoded(domain, config.agent.handcoded)
    return None
