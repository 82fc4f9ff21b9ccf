"""`hmarl init`: everything a dialogue domain needs to be trained, written next to it.

From a domain file alone: a simulator file with neutral tables (docs/simulator-format.md), the hand-coded
gesture file of the baseline, and one experiment file per learner of the paper's comparison (the joint
learner, the verbal-only and hand-coded baselines, and the neural joint learner), every value commented. The
neutral tables are a start, not a model of anyone: every user replies with one of the replies the robot's act
expects, uniformly, and the hand-coded gestures are the first each verbal act is allowed. A researcher
replaces them with what their users do.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from string import Template

from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.errors import ConfigError
from hmarl.files import write_text_atomic
from hmarl.sim.config import DEFAULTS, acknowledgements

TEMPLATES = Path(__file__).with_name("templates")
"""The files `init` fills in: the simulator, gesture and experiment files, and each learner kind's block."""

LEARNERS = ("joint_tabular", "verbal_only", "handcoded", "joint_neural")
"""The experiment files `init` writes, `{domain}_{learner}.yaml` (the names the Quiz's files have)."""


@dataclass(frozen=True)
class Scaffold:
    """What `init` wrote."""

    sim: Path
    gestures: Path
    experiments: tuple[Path, ...]

    @property
    def files(self) -> tuple[Path, ...]:
        return (self.sim, self.gestures, *self.experiments)


def scaffold(domain_path: str | Path, out: str | Path, *, force: bool = False) -> Scaffold:
    """Write the simulator file, the gesture file and the experiment files of the domain at `domain_path` into
    `out`. An existing `out` is refused unless `force` (then only the files named here are replaced)."""
    domain_path, out = Path(domain_path), Path(out)
    domain = load_domain(domain_path)
    if domain.environment is not None:
        raise ConfigError(
            str(domain_path),
            "environment",
            f"domain {domain.name!r} is bound to the gymnasium environment "
            f"{domain.environment.gymnasium_id!r}, which is its own simulator: init writes a simulator file "
            "for a dialogue domain",
        )
    if out.exists() and not force:
        raise ConfigError(
            str(out),
            "--out",
            "exists already: name a new directory, or give --force to replace the files init writes there",
        )
    out.mkdir(parents=True, exist_ok=True)
    domain_from_out = _relative(domain_path, out)
    name = domain.name
    gestures = out / f"{name}_handcoded_gestures.yaml"
    sim = out / f"{name}_users.yaml"
    texts = {
        gestures: gesture_text(domain),
        sim: sim_text(domain, domain_from_out, gestures.name),
    }
    experiments = tuple(out / f"{name}_{learner}.yaml" for learner in LEARNERS)
    for path, learner in zip(experiments, LEARNERS, strict=True):
        texts[path] = experiment_text(domain, learner, domain_from_out, sim.name, gestures.name)
    for path, text in texts.items():
        write_text_atomic(path, text)
    return Scaffold(sim, gestures, experiments)


def _relative(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path.resolve(), start.resolve())).as_posix()


def _quoted(name: str) -> str:
    """A name as a YAML key or value: plain where YAML reads it as the same string."""
    plain = name.replace("_", "").replace("(", "").replace(")", "").replace("-", "").isalnum()
    return name if plain and name[0].isalpha() else '"' + name.replace('"', '\\"') + '"'


def _row(outcomes: tuple[str, ...]) -> str:
    """A table's row: `outcomes` uniformly, each probability to 8 digits (the reader allows 1e-6 off 1)."""
    share = 1.0 / len(outcomes)
    return "{" + ", ".join(f"{_quoted(outcome)}: {share:.8g}" for outcome in outcomes) + "}"


def gesture_text(domain: Domain) -> str:
    """The hand-coded baseline's file: for every verbal act, the first gesture other than no gesture that some
    constraint allows with it (no gesture where none is)."""
    none = domain.nonverbal[domain.none_gesture].name
    lines = []
    for action, allowed in zip(domain.verbal, domain.gestures_with, strict=True):
        others = [g for g in allowed if g != domain.none_gesture]
        gesture = domain.nonverbal[others[0]].name if others else none
        why = "the first gesture allowed with it" if others else "no gesture is allowed with it"
        lines.append(f"  {_quoted(action.name)}: {_quoted(gesture)}   # {why}\n")
    return _filled("gestures.yaml", name=repr(domain.name), gestures="".join(lines))


def sim_text(domain: Domain, domain_file: str, gestures_file: str) -> str:
    """The simulator file with neutral tables, every value commented (the defaults written out)."""
    going_along = acknowledgements(domain)
    responses = ""
    for action in domain.verbal:
        replies = tuple(dict.fromkeys(act for act, _ in action.responses))
        if replies:
            responses += f"  {_quoted(action.name)}: {_row(replies)}   # its expected replies\n"
    initiatives = ""
    for initiative in domain.user_initiatives:
        initiatives += f"    {_quoted(initiative.act)}: [0.0, 0.0]   # neutral: never\n"
    if initiatives:
        head = "  initiatives:   # per-turn probability of a user initiative where the domain allows it\n"
        initiatives = head + initiatives
    return _filled(
        "users.yaml",
        name=repr(domain.name),
        domain=domain_file,
        gestures=gestures_file,
        **{key.partition(".")[2]: _value(value) for key, value in DEFAULTS.items()},
        going_along=_row(going_along),
        going_along_names=", ".join(going_along),
        verbal_responses=responses,
        none=_quoted(domain.nonverbal[domain.none_gesture].name),
        initiatives=initiatives,
        uniform=_row(tuple(g.name for g in domain.nonverbal)),
    )


_LEARNER_TEXT = {
    "joint_tabular": ("tabular", "joint", "The paper's multiagent learner: per subtask, joint (verbal, "
                      "non-verbal) actions learnt together."),
    "verbal_only": ("tabular", "verbal_only", "Baseline 1 of section 4: learnt verbal actions without "
                    "non-verbal ones."),
    "handcoded": ("tabular", "handcoded", "Baseline 2 of section 4: learnt verbal actions with hand-coded "
                  "non-verbal ones."),
    "joint_neural": ("neural", "joint", "The multiagent learner with function approximation: per subtask "
                     "one network whose verbal and non-verbal heads are the two learners."),
}  # fmt: skip


def experiment_text(domain: Domain, learner: str, domain_file: str, sim_file: str, gestures_file: str) -> str:
    """One experiment file, every value commented (docs/training.md lists every key)."""
    kind, nonverbal, about = _LEARNER_TEXT[learner]
    agent = ""
    if nonverbal == "handcoded":
        agent = f"  handcoded: {gestures_file}   # the gesture of each verbal act\n"
    return _filled(
        "experiment.yaml",
        about=about,
        experiment=f"{domain.name}_{learner}",
        domain=domain_file,
        sim=sim_file,
        kind=kind,
        nonverbal=nonverbal,
        agent=agent + (TEMPLATES / f"{kind}.yaml").read_text(),
    )


def _value(value: float | str | tuple[float | str, ...]) -> str:
    """A default as the file writes it: `0.2`, a range `[6, 2]`, a list `[user]`."""
    if isinstance(value, tuple):
        return "[" + ", ".join(map(_value, value)) + "]"
    return f"{value:g}" if isinstance(value, float) else value


def _filled(template: str, **fields: str) -> str:
    """The template file `template` of templates/ with its `${field}`s filled in."""
    return Template((TEMPLATES / template).read_text()).substitute(fields)
