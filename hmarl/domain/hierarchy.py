"""Control flow over the subtask hierarchy: the call stack, model transitions F, and subtask termination.

After each primitive step the executor applies the model transitions F = P(m' | m, s) of section 2 (here
deterministic rules over the state, the user's stochastic acts making them stochastic): a rule whose source
subtask is on the stack either unwinds to an ancestor or moves to a sibling through the common parent. Then
every subtask on top of the stack whose terminal condition holds returns to its parent. The stack is a tuple
of subtask indices, root first; the empty stack means the episode has ended.

It is also the pure stepper of HSMQ-learning's control loop (section 2; Dietterich 2000), as plain data: every
subtask on the stack has an action in progress, a `Frame`, that accumulates the primitive rewards with its own
discount, R = sum_k gamma^k r[t+k+1], and counts its duration tau. `descend` records a choice (and pushes a
child); `advance`, after a primitive step, settles the stack and says which frames completed and how each
one's SMDP transition bootstraps (`Completion`):

- every subtask that is left (it ended, or a transition took control away): a termination, no bootstrap;
- the deepest subtask that stays: a bootstrap over what it may do next; when a transition has pushed a sibling
  for it, what it does next is that sibling, so it bootstraps on calling it alone;
- at a truncation (the step cap, or the environment's), every subtask above that one, whose child is still
  running, bootstraps on calling that child, R + gamma**tau * Q(s', child), since that child is what it would
  go on doing.

The frames that go on are those of the subtasks that stay, less the deepest one's, which has just finished,
and the new frames of the siblings a transition pushed. The executor (`hmarl.executor`) is the rollout built
on this.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask, Transition

Stack = tuple[int, ...]


class ControlChange(NamedTuple):
    """What happened to the stack after a primitive step: the subtasks left (innermost first), the
    transitions taken, and how many subtasks at the bottom of the stack stayed throughout (`stack[:kept]` is
    the part of the stack before that was never left; a subtask left and entered again does not count)."""

    stack: Stack
    left: tuple[int, ...]
    transitions: tuple[str, ...]
    kept: int


def move_to(domain: Domain, stack: Stack, target: int) -> Stack | None:
    """The stack after a transition to `target`: unwind to it, or to the nearest parent of it, and push it."""
    for depth in range(len(stack) - 1, -1, -1):
        if stack[depth] == target:
            return stack[: depth + 1]
        if target in domain.subtasks[stack[depth]].children:
            return (*stack[: depth + 1], target)
    return None


def settle(domain: Domain, stack: Stack, state: State) -> ControlChange:
    """Apply the model transitions, then pop terminated subtasks, after one primitive step."""
    left: list[int] = []
    taken: list[str] = []
    kept = len(stack)
    if _any_holds(domain.transitions_on(stack), state):
        fired: set[int] = set()
        changed = True
        while changed:
            changed = False
            for number, transition in domain.transitions_on(stack):
                if number in fired or not transition.when.holds(state):
                    continue
                moved = move_to(domain, stack, transition.target)
                if moved is None:
                    continue
                common = _common(stack, moved)
                left.extend(reversed(stack[common:]))
                kept = min(kept, common)
                stack = moved
                taken.append(transition.name)
                fired.add(number)
                changed = True
                break
    while stack and domain.subtasks[stack[-1]].terminal.holds(state):
        left.append(stack[-1])
        stack = stack[:-1]
        kept = min(kept, len(stack))
    return ControlChange(stack=stack, left=tuple(left), transitions=tuple(taken), kept=kept)


def ended(stack: Stack) -> ControlChange:
    """The change when the episode has ended (the root's terminal state): every subtask is left."""
    return ControlChange(stack=(), left=tuple(reversed(stack)), transitions=(), kept=0)


def _any_holds(transitions: tuple[tuple[int, Transition], ...], state: State) -> bool:
    # A plain loop, not any(...): settle runs after every primitive step.
    for _, transition in transitions:  # noqa: SIM110
        if transition.when.holds(state):
            return True
    return False


def _common(before: Stack, after: Stack) -> int:
    """The length of the common bottom of two stacks."""
    common = 0
    while common < min(len(before), len(after)) and before[common] == after[common]:
        common += 1
    return common


@dataclass(slots=True)
class Frame:
    """A subtask's action in progress: chosen in its projected `state`, running for `tau` primitive steps so
    far, with the discounted reward `reward` accumulated."""

    subtask: Subtask
    state: State
    action: JointAction
    reward: float = 0.0
    tau: int = 0


class Completion(NamedTuple):
    """A frame whose SMDP transition a step completed. `terminal`: the subtask was left (no bootstrap);
    otherwise it bootstraps over what it may do in the new state, or, with `calls`, on calling that child
    alone."""

    frame: Frame
    terminal: bool
    calls: int | None = None


class Advance(NamedTuple):
    """What a primitive step did to the hierarchy: the control change, the completed transitions in the order
    they are learnt, the frames that go on, and whether the step cut the episode (a truncation)."""

    change: ControlChange
    completed: tuple[Completion, ...]
    frames: list[Frame]
    cut: bool


def descend(frames: list[Frame], subtask: Subtask, state: State, action: JointAction) -> int | None:
    """Record `subtask`'s choice of `action` in its projected `state` as a new frame; the child it calls, if
    any (to push on the stack), else None (a primitive joint action to execute)."""
    frames.append(Frame(subtask, state, action))
    return subtask.slot_child(action[0])


def accumulate(frames: list[Frame], reward: float, discounts: list[float]) -> None:
    """Add one primitive reward to every frame in progress, each with its own discount gamma**tau."""
    for frame in frames:
        frame.reward += discounts[frame.tau] * reward
        frame.tau += 1


def advance(
    domain: Domain, stack: Stack, frames: list[Frame], state: State, *, terminated: bool, truncating: bool
) -> Advance:
    """After a primitive step into the full `state`: settle the stack (model transitions, terminations; an
    environment's termination ends every subtask), then the completions (see the module docstring).
    `truncating` says the step cap or the environment cut the episode here, if it has not ended."""
    change = settle(domain, stack, state)
    if terminated and change.stack:
        change = ended(stack)
    new_stack, staying = change.stack, change.kept
    cut = bool(new_stack) and truncating
    if staying == len(stack) == len(new_stack) and not cut:  # most steps: the subtask in control goes on
        return Advance(change, (Completion(frames[-1], False, None),), frames[:-1], False)
    completed = [Completion(frames[depth], True) for depth in range(len(frames) - 1, staying - 1, -1)]
    if staying:
        pushed = new_stack[staying] if len(new_stack) > staying else None
        completed.append(Completion(frames[staying - 1], False, pushed))
        if cut:
            completed.extend(
                Completion(frames[depth], False, new_stack[depth + 1]) for depth in range(staying - 2, -1, -1)
            )
    going_on = frames[: max(staying - 1, 0)]
    for depth in range(max(staying, 1), len(new_stack)):
        parent = domain.subtasks[new_stack[depth - 1]]
        called = (parent.child_slot(new_stack[depth]), parent.none_slot)
        going_on.append(Frame(parent, parent.project(state), called))
    return Advance(change, tuple(completed), going_on, cut)


def executable(
    domain: Domain, stack: Stack, state: State, allowed: Callable[[Subtask, State], AllowedActions]
) -> dict[tuple[int, int], Stack]:
    """Each primitive joint action (the domain's verbal and non-verbal indices) that the hierarchy allows now,
    under `allowed` (a subtask's allowed set, the executor's: a baseline's restriction included), with the
    stack that takes it: the subtask in control's own first, then those of the children it may call,
    recursively, in slot order; where several stacks reach the same action, the first one takes it (the
    shallowest)."""
    reach: dict[tuple[int, int], Stack] = {}

    def collect(current: Stack) -> None:
        subtask = domain.subtasks[current[-1]]
        children = []
        for verbal_slot, nonverbal_slot in allowed(subtask, state).pairs:
            child = subtask.slot_child(verbal_slot)
            if child is None:
                reach.setdefault((subtask.verbal[verbal_slot], subtask.nonverbal[nonverbal_slot]), current)
            else:
                children.append(child)
        for child in children:
            collect((*current, child))

    collect(stack)
    return reach
