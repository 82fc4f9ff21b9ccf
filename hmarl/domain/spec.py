"""The compiled form of a domain: the MSMDP hierarchy M(i,j) of the paper's section 2, as plain data.

A `Domain` holds the state variables, the verbal and non-verbal actions, the subtasks with their constraints
L(i,j) (which joint actions are allowed in which state), the model transitions F, the effects that update the
dialogue state, and the reward of section 3. States are tuples of value indices over all variables.

Inside a subtask a joint action is a pair of *slots* `(v, nv)`: `v` indexes the subtask's verbal actions
followed by its children (the multi-step actions), `nv` indexes its non-verbal actions. A child is always
paired with the domain's "no gesture" action, as a sub-dialogue is chosen by the verbal learner alone.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, fields
from functools import cached_property
from itertools import pairwise
from operator import itemgetter

import numpy as np

from hmarl.domain.conditions import Condition, State

Assignment = tuple[tuple[int, int], ...]
JointAction = tuple[int, int]
"""A subtask's joint action: (verbal slot, non-verbal slot); a verbal slot past the verbal actions is a child.
"""


def projector(indices: tuple[int, ...]) -> Callable[[State], State]:
    """A fast `state -> tuple(state[i] for i in indices)` (itemgetter, which returns a bare value for one)."""
    if len(indices) == 1:
        only = indices[0]
        return lambda state: (state[only],)
    if not indices:
        return lambda state: ()
    return itemgetter(*indices)


@dataclass(frozen=True, slots=True)
class Variable:
    name: str
    values: tuple[str, ...]
    initial: int = 0
    hidden: bool = False
    """A hidden variable is the environment's memory (e.g. a question counter): no subtask observes it."""


@dataclass(frozen=True, slots=True)
class Effect:
    """State updates as cases: every case whose condition holds in the state *before* the update applies."""

    cases: tuple[tuple[Condition, Assignment], ...] = ()

    def apply(self, state: State) -> State:
        if not self.cases:
            return state
        updated = list(state)
        for condition, assignment in self.cases:
            if condition.holds(state):
                for index, value in assignment:
                    updated[index] = value
        return tuple(updated)

    @property
    def written(self) -> frozenset[int]:
        return frozenset(index for _, assignment in self.cases for index, _ in assignment)


NO_EFFECT = Effect()


@dataclass(frozen=True, slots=True)
class VerbalAction:
    name: str
    speech_act: str
    parameter: str
    utterance: str
    effect: Effect = NO_EFFECT
    responses: tuple[tuple[str, Effect], ...] = ()
    """The user acts this action expects, each with the update it makes once recognised."""

    def response(self, user_act: str) -> Effect | None:
        for act, effect in self.responses:
            if act == user_act:
                return effect
        return None


@dataclass(frozen=True, slots=True)
class NonverbalAction:
    name: str
    description: str


@dataclass(frozen=True, slots=True)
class UserInitiative:
    """A user act that may come at any user turn where `when` holds (a role switch, a request to stop)."""

    act: str
    when: Condition
    effect: Effect


@dataclass(frozen=True, slots=True)
class Rule:
    """One constraint of L(i,j): where `when` holds, these verbal x non-verbal pairs and children are
    allowed."""

    when: Condition
    verbal: tuple[int, ...]
    nonverbal: tuple[int, ...]
    children: tuple[int, ...]
    key: str


@dataclass(frozen=True, eq=False, slots=True)
class AllowedActions:
    """The joint actions L(i,j) allows a subtask in one state, in two forms built once.

    `pairs` lists them in a fixed order (what a table learner iterates); `mask` is the same set as a read-only
    boolean grid over all of the subtask's verbal slots x non-verbal slots (what a network's joint output is
    masked with), and `flat` holds each pair's position in that grid flattened row-major. The constraints are
    a union of products of verbal and non-verbal actions, so the mask does not factor into a verbal mask and a
    non-verbal one. Objects are compared by identity: each is built once per (subtask, state) and cached.
    """

    pairs: tuple[JointAction, ...]
    mask: np.ndarray
    flat: np.ndarray

    @classmethod
    def build(cls, pairs: tuple[JointAction, ...], shape: tuple[int, int]) -> AllowedActions:
        mask = np.zeros(shape, dtype=bool)
        flat = np.array([v * shape[1] + nv for v, nv in pairs], dtype=np.int64)
        mask.reshape(-1)[flat] = True
        mask.flags.writeable = False
        flat.flags.writeable = False
        return cls(pairs=pairs, mask=mask, flat=flat)

    def __len__(self) -> int:
        return len(self.pairs)

    def __iter__(self) -> Iterator[JointAction]:
        return iter(self.pairs)

    def __getitem__(self, position: int) -> JointAction:
        return self.pairs[position]

    def __contains__(self, action: object) -> bool:
        return action in self.pairs


@dataclass(frozen=True, slots=True)
class Subtask:
    """One MSMDP M(i,j) of the hierarchy: its view of the state, its actions, children and constraints."""

    index: int
    level: int
    position: int
    name: str
    variables: tuple[int, ...]
    verbal: tuple[int, ...]
    nonverbal: tuple[int, ...]
    children: tuple[int, ...]
    terminal: Condition
    rules: tuple[Rule, ...]
    none_slot: int
    _allowed_cache: dict[State, AllowedActions] = field(default_factory=dict, compare=False, repr=False)
    _projector: Callable[[State], State] = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_projector", projector(self.variables))

    @property
    def id(self) -> tuple[int, int]:
        """The paper's (level, index) pair; printed as M(level,index)."""
        return (self.level, self.position)

    @property
    def label(self) -> str:
        return f"M({self.level},{self.position}) {self.name}"

    def project(self, state: State) -> State:
        """The subtask's own state: the values of the variables it sees."""
        return self._projector(state)

    def child_slot(self, child: int) -> int:
        return len(self.verbal) + self.children.index(child)

    def slot_child(self, verbal_slot: int) -> int | None:
        """The child subtask behind a verbal slot, or None for a primitive verbal action."""
        offset = verbal_slot - len(self.verbal)
        return self.children[offset] if offset >= 0 else None

    @property
    def joint_shape(self) -> tuple[int, int]:
        """(verbal slots, non-verbal slots): the verbal actions and children, by the non-verbal actions."""
        return (len(self.verbal) + len(self.children), len(self.nonverbal))

    def allowed(self, state: State) -> tuple[JointAction, ...]:
        """The joint actions `(verbal_slot, nonverbal_slot)` that L(i,j) allows in `state`, in a fixed
        order."""
        return self.allowed_actions(state).pairs

    def allowed_actions(self, state: State) -> AllowedActions:
        """What L(i,j) allows in `state`, as pairs and as a mask; computed once per projected state."""
        projected = self.project(state)
        cached = self._allowed_cache.get(projected)
        if cached is not None:
            return cached
        pairs: set[JointAction] = set()
        for rule in self.rules:
            if rule.when.holds(state):
                pairs.update((v, nv) for v in rule.verbal for nv in rule.nonverbal)
                pairs.update((len(self.verbal) + c, self.none_slot) for c in rule.children)
        result = AllowedActions.build(tuple(sorted(pairs)), self.joint_shape)
        self._allowed_cache[projected] = result
        return result


@dataclass(frozen=True, slots=True)
class Transition:
    """A model transition of F: while a `sources` subtask is on the stack and `when` holds, go to `target`."""

    name: str
    sources: frozenset[int]
    when: Condition
    target: int


@dataclass(frozen=True, slots=True)
class RewardEvent:
    name: str
    value: float
    entering: Condition
    """The event fires on a step whose state does not satisfy `entering` before and does after."""


@dataclass(frozen=True, slots=True)
class RewardSpec:
    """Section 3's reward: events (+10 for a correct answer), terminal (+10), repeated state (-10), imitation
    (+1).

    With `from_environment`, the reward is the bound environment's own (Taxi's, say) and the rest is unused.
    """

    events: tuple[RewardEvent, ...]
    terminal: float
    repeated_state: float
    imitation: float
    from_environment: bool = False
    terminal_when: Condition | None = None
    """The terminal states `terminal` is paid on entering; None for the root's terminal states (the end)."""

    @property
    def components(self) -> tuple[str, ...]:
        """The reward's parts, as logged: each event's name (the Quiz's `correct_answer`), then `terminal`,
        `repeated_state` and `imitation`; none where the reward is the environment's."""
        if self.from_environment:
            return ()
        return (
            *dict.fromkeys(event.name for event in self.events),
            "terminal",
            "repeated_state",
            "imitation",
        )


@dataclass(frozen=True, slots=True)
class EnvironmentBinding:
    """A domain whose dynamics are a gymnasium environment's: how its observations and actions map to ours.

    The observation is an integer in mixed radix over `observation` (most significant variable first, each
    variable's values in order), as gymnasium's toy-text environments encode theirs.
    """

    gymnasium_id: str
    observation: tuple[int, ...]
    actions: tuple[int, ...]
    """The environment's action for each verbal action, by verbal index."""


@dataclass(frozen=True)
class DomainStats:
    """What the reachability search of a domain found and counted (`hmarl.domain.analysis.analyse`)."""

    variables: int
    verbal_actions: int
    nonverbal_actions: int
    subtasks: int
    propositional_state_actions: int
    constrained_state_actions: int
    propositional_states: int
    reachable_states: int
    constrained_states: int
    per_subtask: dict[str, tuple[int, int]]
    """Subtask label -> (reachable projected states, allowed state-action pairs in them)."""
    states: dict[str, frozenset[State]] = field(default_factory=dict, compare=False)
    """Subtask name -> the projected states in which it is in control (one per group of equivalent
    confidences)."""
    stacked: dict[str, frozenset[State]] = field(default_factory=dict, compare=False)
    """Subtask name -> the projected states in which it is on the call stack, in control or running a child.
    """

    def as_json(self) -> dict[str, object]:
        """The counts, in the order they are declared, and each subtask's."""
        counts = {f.name: getattr(self, f.name) for f in fields(self) if f.type == "int"}
        each = {
            name: {"states": states, "state_actions": pairs}
            for name, (states, pairs) in self.per_subtask.items()
        }
        return {**counts, "per_subtask": each}


@dataclass(frozen=True)
class Domain:
    name: str
    file: str
    variables: tuple[Variable, ...]
    verbal: tuple[VerbalAction, ...]
    nonverbal: tuple[NonverbalAction, ...]
    nonverbal_groups: dict[str, tuple[int, ...]]
    none_gesture: int
    user_acts: dict[str, str]
    user_initiatives: tuple[UserInitiative, ...]
    confidence_variable: int | None
    subtasks: tuple[Subtask, ...]
    root: int
    transitions: tuple[Transition, ...]
    reward: RewardSpec
    parents: dict[int, tuple[int, ...]] = field(default_factory=dict)
    environment: EnvironmentBinding | None = None
    lengths: dict[str, tuple[int, int]] = field(default_factory=dict)
    """The lengths a file may shorten (`lengths`, `length`): name: (its counter variable, the steps it counts
    to its last value), e.g. the Quiz's `rounds` and `questions`."""
    shortened: bool = False
    """Its file sets a `length` shorter than its counters': some of its base's rules may never apply."""
    acknowledgements: tuple[str, ...] = ()
    """The user acts that only acknowledge what the robot said (`ack`): a person's empty reply is one, and a
    robot line that expects nothing else is answered by a Continue button in `hmarl serve`."""
    gesture_variable: int | None = None
    """The variable that holds the user's last recognised gesture (`seen_gesture`), if the domain has one."""
    searched: DomainStats | None = field(default=None, compare=False, repr=False)
    """What the reachability search found, once it has searched (`hmarl.domain.analysis.analyse`)."""
    _on_stack: dict[tuple[int, ...], tuple[tuple[int, Transition], ...]] = field(
        default_factory=dict, compare=False, repr=False
    )

    def keep_search(self, stats: DomainStats) -> None:
        """Keep what the reachability search found with the domain it describes, so that it is not searched
        again (the search, or the on-disk cache of a search of the same file, `hmarl.domain.cache`)."""
        object.__setattr__(self, "searched", stats)

    def transitions_on(self, stack: tuple[int, ...]) -> tuple[tuple[int, Transition], ...]:
        """The model transitions (numbered in the file's order) that a subtask on `stack` can trigger."""
        cached = self._on_stack.get(stack)
        if cached is None:
            cached = tuple((n, t) for n, t in enumerate(self.transitions) if not t.sources.isdisjoint(stack))
            self._on_stack[stack] = cached
        return cached

    @property
    def observed(self) -> tuple[int, ...]:
        """Indices of the variables that make the observation (all but the hidden ones)."""
        return tuple(i for i, v in enumerate(self.variables) if not v.hidden)

    def initial_state(self) -> State:
        return tuple(v.initial for v in self.variables)

    def variable(self, name: str) -> int:
        for index, variable in enumerate(self.variables):
            if variable.name == name:
                return index
        raise KeyError(name)

    def subtask(self, name: str) -> Subtask:
        for subtask in self.subtasks:
            if subtask.name == name:
                return subtask
        raise KeyError(name)

    def verbal_index(self, name: str) -> int:
        for index, action in enumerate(self.verbal):
            if action.name == name:
                return index
        raise KeyError(name)

    def nonverbal_index(self, name: str) -> int:
        for index, action in enumerate(self.nonverbal):
            if action.name == name:
                return index
        raise KeyError(name)

    @cached_property
    def confidence_midpoints(self) -> tuple[float, ...]:
        """The midpoints between the confidence variable's values, past its first (`null`): a recognition
        score is recorded as the value nearest to it (`hmarl.domain.dynamics.confidence_level`)."""
        index = self.confidence_variable
        levels = [] if index is None else [float(v) for v in self.variables[index].values[1:]]
        return tuple((a + b) / 2 for a, b in pairwise(levels))

    @cached_property
    def gestures_with(self) -> tuple[tuple[int, ...], ...]:
        """By verbal action, the gestures some constraint of some subtask allows with it (global indices)."""
        allowed: list[set[int]] = [set() for _ in self.verbal]
        for subtask in self.subtasks:
            for rule in subtask.rules:
                gestures = {subtask.nonverbal[slot] for slot in rule.nonverbal}
                for slot in rule.verbal:
                    allowed[subtask.verbal[slot]].update(gestures)
        return tuple(tuple(sorted(g)) for g in allowed)

    def describe(self, state: State) -> dict[str, str]:
        return {v.name: v.values[state[i]] for i, v in enumerate(self.variables)}
