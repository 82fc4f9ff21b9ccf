"""A person plays with the trained robot: `hmarl play` (`session`), the person in the simulator's place
(`person`), the rule-based understanding of what they type (`understanding`), and the robot's and the
person's interfaces, whose first implementations are the terminal's (`io`)."""

from hmarl.play.io import Person, PersonLeft, Robot, TerminalPerson, TerminalRobot
from hmarl.play.session import PlayResult, play

__all__ = ["Person", "PersonLeft", "PlayResult", "Robot", "TerminalPerson", "TerminalRobot", "play"]
