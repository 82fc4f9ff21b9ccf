"""Control flow over the subtask hierarchy: the call stack, model transitions F, and subtask termination.

After each primitive step the executor applies the model transitions F = P(m' | m, s) of section 2 (here
deterministic rules over the state, the user's stochastic acts making them stochastic): a rule whose source
subtask is on the stack either unwinds to an ancestor or moves to a sibling through the common parent. Then every
subtask on top of the stack whose terminal condition holds returns to its parent. The stack is a tuple of subtask
indices, root first; the empty stack means the episode has ended.
"""

from __future__ import annotations

from typing import NamedTuple

from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain, Transition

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
