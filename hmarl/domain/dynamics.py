"""A dialogue domain's dynamics as data: (state, verbal action, recognised reply) -> next state.

One exchange (section 2's T(s', tau | s, a) for a single-step joint action): the robot's verbal action applies
its own effect; the user replies; the reply, as the robot recognised it, is understood: a user initiative that
may come now (a role switch, a request to stop), else one of the responses the action expects, else nothing
(the state stays as the robot's action left it). An understood reply first records its recognition confidence,
rounded to the nearest value of the domain's confidence variable, so that an effect that sets the confidence
itself has the last word. Gestures never change the dialogue state, except in a domain that declares
`seen_gesture`: its variable then records the user's gesture as recognised, after every exchange (`seen`).

The environment (`hmarl.envs.dialogue`) and the reachability search (`hmarl.domain.analysis`) both go through
these functions, so what can happen and what does happen cannot disagree.
"""

from __future__ import annotations

from bisect import bisect_left

from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain, Effect

ANY_OTHER_REPLY = None
"""A reply the robot neither expects nor takes as an initiative: understood as nothing."""


def after_action(domain: Domain, state: State, verbal: int) -> State:
    """The state once the robot's verbal action has had its own effect, before the user replies."""
    return domain.verbal[verbal].effect.apply(state)


def confidence_level(domain: Domain, score: float) -> int:
    """The confidence variable's value index nearest to a recognition score (its lowest for anything
    below)."""
    return bisect_left(domain.confidence_midpoints, score) + 1


def understood(domain: Domain, state: State, verbal: int, act: str | None, level: int | None) -> State:
    """The state after the recognised reply `act` (with confidence value `level`) to verbal action `verbal`,
    from `state`, the state after the action's own effect."""
    if act is None:
        return state
    for initiative in domain.user_initiatives:
        if initiative.act == act and initiative.when.holds(state):
            return initiative.effect.apply(_recorded(domain, state, level))
    effect: Effect | None = domain.verbal[verbal].response(act)
    if effect is None:
        return state
    return effect.apply(_recorded(domain, state, level))


def next_state(domain: Domain, state: State, verbal: int, act: str | None, level: int | None) -> State:
    """One whole exchange: the action's effect, then the recognised reply understood."""
    return understood(domain, after_action(domain, state, verbal), verbal, act, level)


def replies_that_matter(domain: Domain, state: State, verbal: int) -> list[str | None]:
    """Every recognised reply that leads somewhere different from `state` (the state after the action): each
    initiative that may come now, each response the action expects, and any other reply (None)."""
    acts: list[str | None] = [i.act for i in domain.user_initiatives if i.when.holds(state)]
    acts += [act for act, _ in domain.verbal[verbal].responses if act not in acts]
    return [*acts, ANY_OTHER_REPLY]


def _recorded(domain: Domain, state: State, level: int | None) -> State:
    index = domain.confidence_variable
    if index is None or level is None:
        return state
    return (*state[:index], level, *state[index + 1 :])


def seen(domain: Domain, state: State, gesture: int) -> State:
    """The state once the domain's `seen_gesture` variable (if any) holds the user's recognised `gesture`."""
    index = domain.gesture_variable
    if index is None:
        return state
    return (*state[:index], gesture, *state[index + 1 :])
