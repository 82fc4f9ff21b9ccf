"""Readings of the paper: the choices its text leaves open that move its result, each a named option.

The paper's Quiz world is fixed where its text is explicit (the reward's values, the 20 % recognition errors,
the Beta confidence scores) and open where it is not. `Reading` names the open choices of the simulator and
the reward; `env.reading` in an experiment file sets them, and `hmarl study` runs the named readings of
`READINGS`. docs/simulator.md quotes the sentence each option rests on, and argues the default.

- `preferences`: how a user's preferred gesture per verbal act relates to the intuitive combinations that the
  hand-coded baseline encodes. `conventional`: users share that convention and each departs from it somewhere
  (the intuitive gesture with the user's conformity, else one of its own); `individual`: every preference is
  the user's own, uniform over the gestures the domain allows with the verbal act, unrelated to the file.
- `user_gesture`: what drives the user's gesture. `preference`: with the user's expressiveness, its preferred
  gesture with the robot's verbal act, else a reaction from P(a^nv,usr | a^nv,sys); `response`: the paper's
  P(a^nv,usr | a^nv,sys) alone.
- `imitation`: what earns the +1 for imitating. `reply`: the robot's gesture equals the user's recognised
  gesture in reply to it, in the same exchange; `previous`: the robot's gesture copies the user's recognised
  gesture of the exchange before.

Whether one user is met for a whole run or a new one each episode is `env.users` (`fixed` or `per_episode`).
Beyond the paper, `configs/domains/quiz_gesture_aware.yaml` gives every subtask the user's last recognised
gesture in its state (`seen_gesture`), so that a policy can copy what it saw, and one policy can adapt to any
user.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from hmarl.paths import QUIZ_GESTURE_AWARE, ROOT
from hmarl.reader import Settings

Preferences = Literal["conventional", "individual"]
UserGesture = Literal["preference", "response"]
Imitation = Literal["reply", "previous"]
UserMode = Literal["fixed", "per_episode"]


@dataclass(frozen=True)
class Reading(Settings):
    """The simulator's and the reward's open choices (module docstring; docs/simulator.md)."""

    preferences: Preferences = "conventional"
    """`conventional`: users mostly share the intuitive combinations; `individual`: unrelated to them."""
    user_gesture: UserGesture = "preference"
    """`preference`: the user's own gesture with the verbal act, else a reaction; `response`: the reaction
    P(a^nv,usr | a^nv,sys) alone."""
    imitation: Imitation = "reply"
    """`reply`: +1 when the user's recognised reply gesture equals the robot's; `previous`: +1 when the
    robot's gesture copies the user's recognised gesture of the exchange before."""


@dataclass(frozen=True)
class NamedReading:
    """One reading of the study: the options, the user mode, and why it is there."""

    name: str
    reading: Reading
    users: UserMode
    text: str
    domain: Path | None = None
    """A domain file instead of the experiment's (the gesture-aware Quiz)."""

    def overrides(self) -> dict[str, Any]:
        """The experiment settings it sets (dotted keys)."""
        settings: dict[str, Any] = {
            "env.users": self.users,
            "env.reading.preferences": self.reading.preferences,
            "env.reading.user_gesture": self.reading.user_gesture,
            "env.reading.imitation": self.reading.imitation,
        }
        if self.domain is not None:
            settings["env.domain"] = str(self.domain)
        return settings

    def described(self) -> dict[str, Any]:
        """The settings as a study reports them: a domain file by its path in the repository, never by where
        the repository lies on the machine that ran the study."""
        shown = self.overrides()
        if self.domain is not None:
            shown["env.domain"] = self.domain.relative_to(ROOT).as_posix()
        return shown


READINGS: dict[str, NamedReading] = {
    reading.name: reading
    for reading in (
        NamedReading("default", Reading(), "fixed",
                     "the default of hmarl reproduce (docs/simulator.md argues it)"),
        NamedReading("individual", Reading(preferences="individual"), "fixed",
                     "preferences unrelated to the intuitive combinations"),
        NamedReading("response", Reading(user_gesture="response"), "fixed",
                     "the user's gesture from P(a^nv,usr | a^nv,sys) alone"),
        NamedReading("previous", Reading(imitation="previous"), "fixed",
                     "+1 for copying the user's previous recognised gesture"),
        NamedReading("per_episode", Reading(), "per_episode", "a new user every episode"),
        NamedReading("aware", Reading(imitation="previous"), "per_episode",
                     "beyond the paper: the user's last recognised gesture in the state, +1 for copying it, "
                     "a new user every episode", QUIZ_GESTURE_AWARE),
    )
}  # fmt: skip
"""The readings `hmarl study` runs by default, fixed before any study was run."""
