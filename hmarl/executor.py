"""The hierarchy executor: HSMQ-learning's control loop (section 2; Dietterich 2000), for any learner.

A call stack of subtasks runs over a primitive environment. The subtask on top chooses a joint action among
those its constraints allow in its own state; a child subtask is pushed, a primitive joint action is executed.
Every subtask on the stack has an action in progress (a frame) that accumulates the primitive rewards with its
own discount, R = sum_k gamma^k r[t+k+1], and counts its duration tau. After each primitive step:

- the model transitions F and the terminations apply (`hmarl.domain.hierarchy.settle`);
- every subtask that is left (it ended, or a transition took control away) learns (s, a, R, tau, s') as a
  termination: no bootstrap;
- the deepest subtask that stays learns (s, a, R, tau, s') with a bootstrap over what it may do in s'; when a
  transition has pushed a sibling for it, what it does next is that sibling, so it bootstraps on that alone;
- a pushed sibling becomes that subtask's new action in progress.

A cap on primitive steps ends a runaway episode as a truncation: every subtask on the stack then learns with a
bootstrap. The executor knows nothing about tables or networks: learners implement `hmarl.learners.Learner`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from hmarl.baselines import GestureRestriction
from hmarl.domain.conditions import State
from hmarl.domain.hierarchy import settle
from hmarl.domain.spec import Domain, Subtask
from hmarl.learners.base import JointAction, Learner, SubtaskTransition


class PrimitiveEnv(Protocol):
    """What the executor needs of an environment: `QuizEnv` and `BoundEnv` both are one."""

    domain: Domain
    state: State

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]: ...

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]: ...


@dataclass(frozen=True, slots=True)
class EpisodeStats:
    """One episode: the undiscounted sum of primitive rewards, its parts where the environment reports them."""

    reward: float
    steps: int
    terminated: bool
    truncated: bool
    components: dict[str, float] = field(default_factory=dict)


@dataclass(slots=True)
class _Frame:
    subtask: Subtask
    state: State
    action: JointAction
    reward: float = 0.0
    tau: int = 0


class Executor:
    """Runs episodes of a domain's hierarchy over `env`, with `learner` choosing and learning.

    Args:
        env: the primitive environment (its `state` is the full domain state).
        learner: chooses joint actions and learns from SMDP transitions.
        max_steps: cap on primitive steps per episode (a truncation).
        restriction: fixes the non-verbal slot (the paper's baselines); None lets the learner choose it.
    """

    def __init__(
        self,
        env: PrimitiveEnv,
        learner: Learner,
        *,
        max_steps: int = 200,
        restriction: GestureRestriction | None = None,
    ) -> None:
        self.env = env
        self.domain = env.domain
        self.learner = learner
        self.max_steps = max_steps
        self.restriction = restriction
        self._discounts = [learner.gamma**k for k in range(max_steps + 1)]
        self._last: tuple[int, State, State, tuple[JointAction, ...]] = (-1, (), (), ())

    def allowed(self, subtask: Subtask, state: State) -> tuple[JointAction, ...]:
        allowed = subtask.allowed(state)
        return allowed if self.restriction is None else self.restriction.restrict(subtask, allowed)

    def _view(self, subtask: Subtask, full: State) -> tuple[State, tuple[JointAction, ...]]:
        """A subtask's projected state and allowed joint actions, remembered for the last (subtask, state):
        the bootstrap after a step and the next choice usually ask the same."""
        index, last_full, projected, allowed = self._last
        if index == subtask.index and last_full is full:
            return projected, allowed
        projected, allowed = subtask.project(full), self.allowed(subtask, full)
        self._last = (subtask.index, full, projected, allowed)
        return projected, allowed

    def run_episode(
        self,
        rng: np.random.Generator,
        *,
        explore: bool = True,
        learn: bool = True,
        seed: int | None = None,
        start: State | None = None,
    ) -> EpisodeStats:
        """One episode from `env.reset(seed=seed)` (or from the start state `start`, where the env can)."""
        env, domain, learner = self.env, self.domain, self.learner
        if start is not None:
            env.reset_to(start)  # type: ignore[attr-defined]
        else:
            env.reset(seed=seed)
        stack: tuple[int, ...] = (domain.root,)
        frames: list[_Frame] = []
        discounts = self._discounts
        steps, total = 0, 0.0
        sums: list[float] = []
        named: Any = None
        terminated = truncated = False
        while stack:
            subtask = domain.subtasks[stack[-1]]
            full = env.state
            projected, allowed = self._view(subtask, full)
            if not allowed:
                raise RuntimeError(f"{subtask.label} allows no joint action in {domain.describe(full)}")
            action = learner.act(subtask, projected, allowed, rng, explore=explore)
            frames.append(_Frame(subtask, projected, action))
            child = subtask.slot_child(action[0])
            if child is not None:
                stack = (*stack, child)
                continue

            _, reward, terminated, truncated, info = env.step(
                (subtask.verbal[action[0]], subtask.nonverbal[action[1]])
            )
            steps += 1
            total += reward
            parts = info.get("reward_components")
            if parts is not None:
                sums = [a + b for a, b in zip(sums, parts, strict=True)] if sums else list(parts)
                named = parts
            for frame in frames:
                frame.reward += discounts[frame.tau] * reward
                frame.tau += 1
            full = env.state

            new_stack = () if terminated else settle(domain, stack, full).stack
            if new_stack and (truncated or steps >= self.max_steps):
                truncated = True
                if learn:
                    for frame in frames:
                        self._learn(frame, full, None, terminal=False)
                break
            kept = _common_prefix(stack, new_stack)
            if learn:
                for depth in range(len(frames) - 1, kept - 1, -1):
                    self._learn(frames[depth], full, (), terminal=True)
                if kept >= 1:
                    frame = frames[kept - 1]
                    if len(new_stack) > kept:
                        forced = (frame.subtask.child_slot(new_stack[kept]), frame.subtask.none_slot)
                        self._learn(frame, full, (forced,), terminal=False)
                    else:
                        self._learn(frame, full, None, terminal=False)
            frames = frames[: max(kept - 1, 0)]
            for depth in range(max(kept, 1), len(new_stack)):
                parent = domain.subtasks[new_stack[depth - 1]]
                forced = (parent.child_slot(new_stack[depth]), parent.none_slot)
                frames.append(_Frame(parent, parent.project(full), forced))
            stack = new_stack
        components = dict(zip(named._fields, sums, strict=True)) if named is not None else {}
        return EpisodeStats(
            reward=total, steps=steps, terminated=terminated, truncated=truncated, components=components
        )

    def _learn(
        self, frame: _Frame, full: State, next_allowed: tuple[JointAction, ...] | None, *, terminal: bool
    ) -> None:
        """Hand a finished frame to the learner; `next_allowed=None` bootstraps over what it may do next."""
        projected, allowed = self._view(frame.subtask, full)
        self.learner.learn(
            frame.subtask,
            SubtaskTransition(
                state=frame.state,
                action=frame.action,
                reward=frame.reward,
                tau=frame.tau,
                next_state=projected,
                next_allowed=allowed if next_allowed is None else next_allowed,
                terminal=terminal,
            ),
        )


def _common_prefix(before: Sequence[int], after: Sequence[int]) -> int:
    if before == after:
        return len(before)
    common = 0
    while common < min(len(before), len(after)) and before[common] == after[common]:
        common += 1
    return common
