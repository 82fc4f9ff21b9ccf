"""The hierarchy executor: HSMQ-learning's control loop (section 2; Dietterich 2000), for any learner.

A call stack of subtasks runs over a primitive environment. The subtask on top chooses a joint action among
those its constraints allow in its own state; a child subtask is pushed, a primitive joint action is executed.
Every subtask on the stack has an action in progress (a frame) that accumulates the primitive rewards with its
own discount, R = sum_k gamma^k r[t+k+1], and counts its duration tau. After each primitive step the model
transitions F and the terminations apply (`hmarl.domain.hierarchy.settle`), and then:

- every subtask that is left (it ended, or a transition took control away) learns (s, a, R, tau, s') as a
  termination: no bootstrap;
- the deepest subtask that stays learns (s, a, R, tau, s') with a bootstrap over what it may do in s'; when a
  transition has pushed a sibling for it, what it does next is that sibling, so it bootstraps on that alone;
- a pushed sibling becomes that subtask's new action in progress.

The executor is the one walker of the call stack: training, evaluation, `hmarl simulate` and `hmarl play`
all run on it, with learning and exploring as flags, and an observer that sees every primitive step (`Step`).
It owns the cap on an episode's primitive steps. A cap (or the environment's own truncation) ends a runaway episode after the same updates,
and then the subtasks above the deepest staying one, whose children are still running, learn too: each
bootstraps on the child it is running, R + gamma**tau * Q(s', child), since that child is what it would go on
doing; none takes an optimistic max over its own actions. The executor knows nothing about tables or networks:
learners implement `hmarl.learners.Learner`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from hmarl.baselines import GestureRestriction, make_restriction
from hmarl.domain.conditions import State
from hmarl.domain.hierarchy import ControlChange, Stack, ended, settle
from hmarl.domain.spec import Domain, Subtask
from hmarl.learners.base import AllowedActions, JointAction, Policy, SubtaskTransition, UpdateStats

if TYPE_CHECKING:
    from hmarl.config import ExperimentConfig


class PrimitiveEnv(Protocol):
    """What the executor needs of an environment: `QuizEnv` and `BoundEnv` both are one."""

    domain: Domain
    state: State

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]: ...

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]: ...

    def reset_to(self, state: State) -> Any:
        """Start an episode in the full state `state`."""
        ...


@dataclass(frozen=True, slots=True)
class Step:
    """One primitive step as an observer sees it, after the environment has answered.

    `stack` is the call stack and `state` the full state when the action was chosen (the stack's top is
    `subtask`; the state after the step is the environment's), `action` the joint action as
    the subtask's (verbal slot, non-verbal slot), `verbal`/`nonverbal` the same as the domain's action indices;
    `info` is what the environment's `step` returned, and `change` what the hierarchy did after the step (its
    `stack` is the stack the next choice is made on; empty when the episode has ended).
    """

    number: int
    subtask: Subtask
    stack: Stack
    state: State
    action: JointAction
    verbal: int
    nonverbal: int
    reward: float
    info: dict[str, Any]
    change: ControlChange
    terminated: bool
    truncated: bool


Observer = Callable[[Step], None]
"""Receives every primitive step of an episode, in order."""


@dataclass(frozen=True, slots=True)
class LearningSummary:
    """A subtask's learning over one episode: how many updates its learner made, their mean absolute TD error
    and mean Q(s, a), and the mean loss of those that minimised one (None if none did)."""

    updates: int
    td_error: float
    q: float
    loss: float | None


@dataclass(frozen=True, slots=True)
class EpisodeStats:
    """One episode: the undiscounted sum of primitive rewards, its parts where the environment reports them,
    and, by subtask name, what its learner measured while learning."""

    reward: float
    steps: int
    terminated: bool
    truncated: bool
    components: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    """By reward component, the steps on which it was paid (correct answers, imitations, repeated states...)."""
    measured: tuple[tuple[str, UpdateStats], ...] = field(default=(), compare=False, repr=False)
    """Each update's statistics with its subtask's name, in order."""

    @property
    def learning(self) -> dict[str, LearningSummary]:
        """By subtask name, the means of what its learner measured (computed when asked: most episodes of a
        run are never asked)."""
        return _summaries(self.measured)


@dataclass(slots=True)
class _Frame:
    subtask: Subtask
    state: State
    action: JointAction
    reward: float = 0.0
    tau: int = 0


def _summaries(measured: tuple[tuple[str, UpdateStats], ...]) -> dict[str, LearningSummary]:
    by_subtask: dict[str, list[UpdateStats]] = {}
    for name, stats in measured:
        by_subtask.setdefault(name, []).append(stats)
    summaries = {}
    for name, updates in by_subtask.items():
        losses = [s.loss for s in updates if s.loss is not None]
        summaries[name] = LearningSummary(
            updates=len(updates),
            td_error=sum(s.td_error for s in updates) / len(updates),
            q=sum(s.q for s in updates) / len(updates),
            loss=sum(losses) / len(losses) if losses else None,
        )
    return summaries


class Executor:
    """Runs episodes of a domain's hierarchy over `env`, with `learner` choosing and learning.

    Args:
        env: the primitive environment (its `state` is the full domain state).
        learner: chooses joint actions and learns from SMDP transitions (a fixed `Policy` learns nothing).
        max_steps: cap on primitive steps per episode (a truncation).
        restriction: fixes the non-verbal slot (the paper's baselines); None lets the learner choose it.
    """

    def __init__(
        self,
        env: PrimitiveEnv,
        learner: Policy,
        *,
        max_steps: int = 200,
        restriction: GestureRestriction | None = None,
    ) -> None:
        if max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        self.env = env
        self.domain = env.domain
        self.learner = learner
        self.max_steps = max_steps
        self.restriction = restriction
        self._discounts = [learner.gamma**k for k in range(max_steps + 1)]
        self._last: tuple[int, State, State, AllowedActions | None] = (-1, (), (), None)
        self._nothing = [AllowedActions.build((), s.joint_shape) for s in self.domain.subtasks]
        self._calls: dict[tuple[int, int], AllowedActions] = {}
        self._measured: list[tuple[str, UpdateStats]] = []

    def allowed(self, subtask: Subtask, state: State) -> AllowedActions:
        """What the subtask may do in the full state `state` (under the baseline's restriction, if any)."""
        allowed = subtask.allowed_actions(state)
        return allowed if self.restriction is None else self.restriction.restrict_actions(subtask, allowed)

    def _view(self, subtask: Subtask, full: State) -> tuple[State, AllowedActions]:
        """A subtask's projected state and allowed joint actions, remembered for the last (subtask, state):
        the bootstrap after a step and the next choice usually ask the same."""
        index, last_full, projected, allowed = self._last
        if index == subtask.index and last_full is full and allowed is not None:
            return projected, allowed
        projected, allowed = subtask.project(full), self.allowed(subtask, full)
        self._last = (subtask.index, full, projected, allowed)
        return projected, allowed

    def _calling(self, parent: Subtask, child: int) -> AllowedActions:
        """The one joint action of `parent` that calls `child`: what it bootstraps on when the child is what it
        does next (a transition pushed it, or it is still running at a truncation)."""
        key = (parent.index, child)
        calling = self._calls.get(key)
        if calling is None:
            pair = (parent.child_slot(child), parent.none_slot)
            calling = self._calls[key] = AllowedActions.build((pair,), parent.joint_shape)
        return calling

    def run_episode(
        self,
        rng: np.random.Generator,
        *,
        explore: bool = True,
        learn: bool = True,
        seed: int | None = None,
        start: State | None = None,
        observer: Observer | None = None,
    ) -> EpisodeStats:
        """One episode from `env.reset(seed=seed)` (or from the full state `start`), choosing with `rng`
        (exploring if `explore`), learning if `learn`, and telling `observer` each primitive step."""
        env, domain, learner = self.env, self.domain, self.learner
        if start is not None:
            env.reset_to(start)
        else:
            env.reset(seed=seed)
        stack: Stack = (domain.root,)
        frames: list[_Frame] = []
        discounts = self._discounts
        steps, total = 0, 0.0
        parts_per_step: list[Any] = []
        self._measured = []
        terminated = truncated = False
        while stack:
            subtask = domain.subtasks[stack[-1]]
            full = env.state
            projected, allowed = self._view(subtask, full)
            if not allowed.pairs:
                raise RuntimeError(f"{subtask.label} allows no joint action in {domain.describe(full)}")
            action = learner.act(subtask, projected, allowed, rng, explore=explore)
            frames.append(_Frame(subtask, projected, action))
            child = subtask.slot_child(action[0])
            if child is not None:
                stack = (*stack, child)
                continue

            verbal, nonverbal = subtask.verbal[action[0]], subtask.nonverbal[action[1]]
            _, reward, terminated, truncated, info = env.step((verbal, nonverbal))
            steps += 1
            total += reward
            parts = info.get("reward_components")
            if parts is not None:
                parts_per_step.append(parts)
            for frame in frames:
                frame.reward += discounts[frame.tau] * reward
                frame.tau += 1
            before, full = full, env.state

            change = settle(domain, stack, full)
            if terminated and change.stack:
                change = ended(stack)
            new_stack = change.stack
            truncated = bool(new_stack) and (truncated or steps >= self.max_steps)
            if learn:
                self._learn_after_step(frames, new_stack, change.kept, full, cut=truncated)
            if observer is not None:
                observer(
                    Step(
                        number=steps,
                        subtask=subtask,
                        stack=stack,
                        state=before,
                        action=action,
                        verbal=verbal,
                        nonverbal=nonverbal,
                        reward=reward,
                        info=info,
                        change=change,
                        terminated=terminated,
                        truncated=truncated,
                    )
                )
            if truncated:
                break
            # Keep the actions in progress of the subtasks that stay, less the deepest one's, which has just
            # finished; then add those of the siblings that a transition pushed.
            staying = change.kept
            frames = frames[: max(staying - 1, 0)]
            for depth in range(max(staying, 1), len(new_stack)):
                parent = domain.subtasks[new_stack[depth - 1]]
                called = (parent.child_slot(new_stack[depth]), parent.none_slot)
                frames.append(_Frame(parent, parent.project(full), called))
            stack = new_stack
        components: dict[str, float] = {}
        counts: dict[str, int] = {}
        if parts_per_step:
            names = parts_per_step[0]._fields
            for name, column in zip(names, zip(*parts_per_step, strict=True), strict=True):
                components[name] = sum(column)
                counts[name] = sum(1 for value in column if value)
        return EpisodeStats(
            reward=total,
            steps=steps,
            terminated=terminated,
            truncated=truncated,
            components=components,
            counts=counts,
            measured=tuple(self._measured),
        )

    def _learn_after_step(
        self, frames: list[_Frame], new_stack: tuple[int, ...], staying: int, full: State, *, cut: bool
    ) -> None:
        """The updates after a primitive step. `frames[d]` is the action in progress of the subtask at depth d
        of the stack before the step; the first `staying` of those subtasks are still on `new_stack`."""
        for depth in range(len(frames) - 1, staying - 1, -1):  # the subtasks left, innermost first
            left = frames[depth]
            self._learn(left, full, self._nothing[left.subtask.index], terminal=True)
        if staying == 0:
            return
        deepest = frames[staying - 1]
        pushed = new_stack[staying] if len(new_stack) > staying else None
        self._learn(
            deepest, full, None if pushed is None else self._calling(deepest.subtask, pushed), terminal=False
        )
        if cut:
            for depth in range(staying - 2, -1, -1):
                running = new_stack[depth + 1]
                self._learn(
                    frames[depth], full, self._calling(frames[depth].subtask, running), terminal=False
                )

    def _learn(
        self, frame: _Frame, full: State, next_allowed: AllowedActions | None, *, terminal: bool
    ) -> None:
        """Hand a finished frame to the learner; `next_allowed=None` bootstraps over what it may do next."""
        subtask = frame.subtask
        projected, allowed = self._view(subtask, full)
        if next_allowed is None:
            if not allowed.pairs:
                raise RuntimeError(f"{subtask.label} allows no joint action in {self.domain.describe(full)}")
            next_allowed = allowed
        measured = self.learner.learn(
            subtask,
            SubtaskTransition(
                state=frame.state,
                action=frame.action,
                reward=frame.reward,
                tau=frame.tau,
                next_state=projected,
                next_allowed=next_allowed,
                terminal=terminal,
            ),
        )
        if measured is not None:
            self._measured.append((subtask.name, measured))


def make_executor(config: ExperimentConfig, policy: Policy, env: PrimitiveEnv) -> Executor:
    """The executor of an experiment: its step cap and its baseline's gesture restriction."""
    return Executor(
        env, policy, max_steps=config.env.max_steps, restriction=make_restriction(config, env.domain)
    )
