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

from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.errors import ConfigError
from hmarl.files import write_text_atomic
from hmarl.sim.config import DEFAULTS, acknowledgements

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
    lines = [
        f"# The hand-coded non-verbal baseline of {domain.name!r} (section 4 of the paper): one gesture for "
        f"every verbal",
        "# action. Written by `hmarl init` as a placeholder: the first gesture the constraints allow with "
        "each act.",
        "# Replace each with the gesture people find natural with it; the simulated users' shared convention",
        "# (`users.intuitive_gestures` of the simulator file) is this file too.",
        "gestures:",
    ]
    for action, allowed in zip(domain.verbal, domain.gestures_with, strict=True):
        others = [g for g in allowed if g != domain.none_gesture]
        gesture = domain.nonverbal[others[0]].name if others else none
        why = "the first gesture allowed with it" if others else "no gesture is allowed with it"
        lines.append(f"  {_quoted(action.name)}: {_quoted(gesture)}   # {why}")
    return "\n".join(lines) + "\n"


def sim_text(domain: Domain, domain_file: str, gestures_file: str) -> str:
    """The simulator file with neutral tables, every value commented (the defaults written out)."""
    none = domain.nonverbal[domain.none_gesture].name
    speech, gesture = DEFAULTS["recognition.speech_error"], DEFAULTS["recognition.gesture_error"]
    good, bad = DEFAULTS["recognition.good_confidence"], DEFAULTS["recognition.bad_confidence"]
    conformity, expressiveness = DEFAULTS["users.conformity"], DEFAULTS["users.expressiveness"]
    lines = [
        f"# The simulated users of {domain.name!r} (docs/simulator-format.md), written by `hmarl init` with "
        f"neutral",
        "# tables: replace them with what your users do. Every key below may be left out; its default is the "
        "value",
        "# written here.",
        f"domain: {domain_file}   # the domain file, relative to this one",
        "",
        "recognition:",
        f"  speech_error: {speech:g}          # P(a user act is recognised as another), the paper's 20 %",
        f"  gesture_error: {gesture:g}         # P(a gesture is recognised as another)",
        f"  good_confidence: [{good[0]:g}, {good[1]:g}]  # Beta(alpha, beta) of a correct recognition's "
        f"confidence",
        f"  bad_confidence: [{bad[0]:g}, {bad[1]:g}]   # ... and of a wrong one's",
        "",
        "# P(user act | robot's verbal act): neutral, each act answered uniformly with one of the replies it "
        "expects;",
        "# the `default:` row answers every act not listed (here: those that expect no reply).",
        "verbal_responses:",
    ]
    going_along = acknowledgements(domain)
    lines.append(
        f"  default: {_row(going_along)}   # acts the user goes along with: {', '.join(going_along)}"
    )
    for action in domain.verbal:
        replies = tuple(dict.fromkeys(act for act, _ in action.responses))
        if replies:
            lines.append(f"  {_quoted(action.name)}: {_row(replies)}   # its expected replies")
    lines += [
        "",
        "# P(user gesture | robot's gesture), the reaction when the user does not make its own preferred "
        "gesture.",
        "# `same` stands for the robot's gesture (the user mirrors it). Neutral: no gesture in reaction.",
        "gesture_responses:",
        f"  default: {{{_quoted(none)}: 1.0}}   # every gesture not listed: no gesture in reaction",
        "",
        "# Users differ: each draws a value from every range when it is created, and a preferred gesture for "
        "every",
        "# verbal act (the intuitive one with its conformity, else its own from `preferred_gestures`).",
        "users:",
        f"  intuitive_gestures: {gestures_file}   # the convention most users share (leave out: none)",
        f"  conformity: [{conformity[0]:g}, {conformity[1]:g}]   # share of a user's preferences that are "
        f"the intuitive gesture",
        f"  expressiveness: [{expressiveness[0]:g}, {expressiveness[1]:g}]   # P(the user makes its "
        f"preferred gesture, not a reaction)",
        "  names: [user]   # the names a user may give",
    ]
    if domain.user_initiatives:
        lines.append(
            "  initiatives:   # per-turn probability of a user initiative where the domain allows it"
        )
        for initiative in domain.user_initiatives:
            lines.append(f"    {_quoted(initiative.act)}: [0.0, 0.0]   # neutral: never")
    lines += [
        "  preferred_gestures:   # per speech act of the robot (or default): a user's own preferred gesture",
        f"    default: {_row(tuple(g.name for g in domain.nonverbal))}   # neutral: uniform",
    ]
    return "\n".join(lines) + "\n"


_LEARNER_TEXT = {
    "joint_tabular": ("The paper's multiagent learner: per subtask, joint (verbal, non-verbal) actions "
                      "learnt together.", "tabular", "joint"),
    "verbal_only": ("Baseline 1 of section 4: learnt verbal actions without non-verbal ones.", "tabular",
                    "verbal_only"),
    "handcoded": ("Baseline 2 of section 4: learnt verbal actions with hand-coded non-verbal ones.",
    "tabular",
                  "handcoded"),
    "joint_neural": ("The multiagent learner with function approximation: per subtask one network whose "
                     "verbal and non-verbal heads are the two learners.", "neural", "joint"),
}  # fmt: skip


def experiment_text(domain: Domain, learner: str, domain_file: str, sim_file: str, gestures_file: str) -> str:
    """One experiment file, every value commented (docs/training.md lists every key)."""
    about, kind, nonverbal = _LEARNER_TEXT[learner]
    lines = [
        f"# {about}",
        f"experiment: {domain.name}_{learner}   # the run's name",
        "env:",
        f"  domain: {domain_file}   # the domain file, relative to this one",
        f"  sim: {sim_file}   # the simulator file",
        "  users: fixed   # one user per run (each seed its own); per_episode: a new user every episode",
        "  max_steps: 200   # cap on a dialogue's exchanges",
        "agent:",
        f"  kind: {kind}   # tabular (HSMQ-learning) or neural",
        f"  nonverbal: {nonverbal}   # joint, verbal_only, handcoded or oracle",
    ]
    if nonverbal == "handcoded":
        lines.append(f"  handcoded: {gestures_file}   # the gesture of each verbal act")
    if kind == "tabular":
        lines += [
            "  tabular:",
            "    gamma: 0.99   # discount per primitive step (SMDP: gamma^tau over a child's tau steps)",
            "    epsilon: 0.01   # exploration rate",
            "    initial_q: 0.01   # every Q value before its first update",
            "    alpha_schedule: visits   # alpha = 100 / (100 + visits of (s, a)): docs/learning.md",
        ]
    else:
        lines += [
            "  neural:",
            "    gamma: 0.99   # discount per primitive step",
            "    encoding: one_hot   # a one-hot code per variable of the subtask's state",
            "    hidden: [64]   # hidden layer widths",
            "    head: factored   # Q(s, v, nv) = Q_v(s, v) + Q_nv(s, nv)",
            "    optimizer: adam   # adam or sgd",
            "    lr: 0.001   # learning rate",
            "    batch_size: 64   # transitions per update",
            "    buffer_size: 50000   # replay buffer, per subtask",
            "    learning_starts: 500   # transitions stored before the first update",
            "    update_every: 4   # transitions between updates",
            "    target: soft   # a Polyak-averaged target network",
            "    target_rate: 0.01   # its rate",
            "    epsilon: 0.01   # exploration rate",
        ]
    lines += [
        "train:",
        "  episodes: 5000   # dialogues to train on",
        "  seed: 0   # the run's seed (hmarl train --seed S)",
        "  checkpoint_every: 1000   # episodes between checkpoints (hmarl train --resume continues from the "
        "last)",
        "  keep_checkpoints: 3   # checkpoints kept",
        "  log_every: 50   # at most this many episodes per TensorBoard point",
    ]
    return "\n".join(lines) + "\n"
