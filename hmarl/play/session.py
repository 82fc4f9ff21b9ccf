"""`hmarl play`: a person plays dialogues with a trained robot, which may go on learning from them.

The trained learner's greedy policy runs on the executor (the one walker of the hierarchy) over a dialogue
environment whose user is the person (`PersonUser`), under the run's own constraints and gesture restriction.
With `learn`, every SMDP transition of the live interaction updates the learner with the same reward as in
training (HSMQ-learning, section 2), and the updated learner is saved to a new run directory when the session
ends, never over the one that was loaded; it goes on from the run's last checkpoint, where all the learner's
state is (a neural learner's replay buffers and optimisers too). Each exchange is appended to a JSONL
transcript.
"""

from __future__ import annotations

import json
import secrets
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from hmarl.domain.spec import Domain
from hmarl.envs.dialogue import DialogueEnv
from hmarl.errors import ConfigError
from hmarl.executor import Executor, Step
from hmarl.learners import Learner
from hmarl.play.io import Person, PersonLeft, Robot
from hmarl.play.person import PersonUser
from hmarl.play.understanding import Expecting, understand
from hmarl.runs import checkpoints
from hmarl.runs.config import ExperimentConfig
from hmarl.runs.directory import prepare, write_config, write_run_info
from hmarl.runs.evaluation import load_run
from hmarl.runs.factory import stamp
from hmarl.runs.restrictions import make_restriction
from hmarl.seeding import RunSeeds
from hmarl.sim.config import load_sim_config

TRANSCRIPT_FIELDS = (
    "turn", "dialogue", "subtask", "robot_act", "gesture", "utterance", "person_text", "attempts",
    "parsed_act", "confidence", "value", "person_gesture", "reward", "reward_components", "transitions",
)  # fmt: skip
"""The keys of each transcript line."""


@dataclass(frozen=True)
class PlayResult:
    dialogues: int
    """Dialogues played to their end."""
    turns: int
    reward: float
    ended: str
    """`finished` (the person did not want another dialogue), `left` (end of input) or `interrupted`."""
    transcript: Path
    saved: Path | None
    """The new run directory holding what was learnt, with `learn`."""


def play(
    source: Path,
    *,
    robot: Robot,
    person: Person,
    learn: bool = False,
    explore: bool = False,
    transcript: Path | None = None,
    save: Path | None = None,
    seed: int | None = None,
) -> PlayResult:
    """Play dialogues between the policy of `source` (a run directory or a checkpoint file) and a person
    until they want no more, leave (end of input) or press Ctrl-C; see the module docstring. The robot acts
    greedily unless `explore` (then with the learner's epsilon, as in training)."""
    # Learning goes on from the run's last checkpoint where there is one: it holds all the learner's state
    # (the neural learner's replay buffers and optimisers, the table's visit counts), the learner file only
    # what acting needs.
    latest = checkpoints.latest(source) if learn and source.is_dir() else None
    trained = load_run(source if latest is None else latest)
    config, train_seed, learner, domain = trained.config, trained.seed, trained.learner, trained.domain
    _check_dialogue(config, domain, source)
    assert config.env.sim is not None
    sim = load_sim_config(config.env.sim, domain=domain, settings=config.env.sim_settings, given=str(source))
    transcript = _new_transcript(source) if transcript is None else transcript
    stream = _open_new(transcript, "--transcript")
    lock = None
    if learn:
        save = _new_run(source) if save is None else save
        try:
            lock = prepare(save, replace=False, option="--save", existing="name a new directory")
        except ConfigError:
            stream.close()
            transcript.unlink()
            raise
    seed = secrets.randbits(31) if seed is None else seed

    user = PersonUser(sim, robot, person)
    env = DialogueEnv(user)
    executor = Executor(
        env, learner, max_steps=config.env.max_steps, restriction=make_restriction(config, domain, env)
    )
    record = _Transcript(stream, user, robot)
    streams = RunSeeds(seed)
    rng = streams.generator("exploration")
    robot.note(
        f"playing with {source}{' (learning from you)' if learn else ''}. Type what you say after 'you>' and "
        f"your gesture after 'your gesture>'; Ctrl-D or Ctrl-C ends.\n{user.menu()}"
    )
    dialogues, ended = 0, "finished"
    try:
        while True:
            record.dialogue = dialogues + 1
            stats = executor.run_episode(
                rng,
                explore=explore,
                learn=learn,
                seed=streams.integer("dialogues") if dialogues == 0 else None,
                observer=record,
            )
            dialogues += 1
            cut = " (the step cap ended it)" if stats.truncated else ""
            robot.note(f"dialogue {dialogues} over{cut}: reward {stats.reward:+g} in {stats.steps} exchanges")
            if not _again(person, robot):
                break
    except PersonLeft:
        ended = "left"
    except KeyboardInterrupt:
        ended = "interrupted"
    finally:
        stream.close()
    saved = None
    if learn:
        assert save is not None and lock is not None
        with lock:
            save_run(save, config, domain, train_seed, learner, {"from": str(source), "dialogues": dialogues})
        saved = save
    robot.note(
        f"{record.turns} exchanges, reward {record.reward:+g}; transcript: {transcript}"
        + (f"; what was learnt: {saved} (hmarl play {saved})" if saved else "")
    )
    return PlayResult(dialogues, record.turns, record.reward, ended, transcript, saved)


class _Transcript:
    """An executor observer: one JSON object per exchange, written and flushed as it happens, and a note of
    the reward to the person."""

    def __init__(self, stream: IO[str], user: PersonUser, robot: Robot) -> None:
        self.stream, self.user, self.robot = stream, user, robot
        self.dialogue = 1
        self.turns = 0
        self.reward = 0.0

    def __call__(self, step: Step) -> None:
        exchange = self.user.last
        assert exchange is not None
        domain = self.user.domain
        self.turns += 1
        self.reward += step.reward
        parts = step.info["reward_components"]._asdict()
        line = {
            "turn": self.turns,
            "dialogue": self.dialogue,
            "subtask": step.subtask.name,
            "robot_act": domain.verbal[step.verbal].name,
            "gesture": domain.nonverbal[step.nonverbal].name,
            "utterance": exchange.utterance,
            "person_text": exchange.texts[-1],
            "attempts": len(exchange.texts),
            "parsed_act": exchange.understood.act,
            "confidence": exchange.understood.confidence,
            "value": exchange.understood.value,
            "person_gesture": exchange.gesture,
            "reward": step.reward,
            "reward_components": parts,
            "transitions": list(step.change.transitions),
        }
        self.stream.write(json.dumps(line, ensure_ascii=False) + "\n")
        self.stream.flush()
        paid = ", ".join(f"{name} {value:+g}" for name, value in parts.items() if value)
        self.robot.note(f"reward {step.reward:+g}" + (f" ({paid})" if paid else ""))


def _again(person: Person, robot: Robot) -> bool:
    expecting = Expecting(acts=frozenset({"yes", "no"}))
    for _ in range(3):
        reply = understand(person.speech("another dialogue? (yes/no)> "), expecting)
        if reply is not None and reply.act in ("yes", "no", "stop"):
            return reply.act == "yes"
        robot.note("yes or no?")
    return False


def _check_dialogue(config: ExperimentConfig, domain: Domain, source: Path) -> None:
    if domain.environment is not None or config.env.sim is None:
        raise ConfigError(
            str(source), "env.domain", f"play needs a dialogue domain; {domain.name!r} is not one"
        )


def _run_of(source: Path) -> Path:
    """The run directory of `source` (itself, or the run of one of its checkpoint files)."""
    return source.parent.parent if source.is_file() and source.parent.name == "checkpoints" else source


def _new_transcript(source: Path) -> Path:
    """runs/RUN-play-{time}.jsonl under the current directory, never inside the run (which may be the
    package's)."""
    base = Path("runs") / f"{_run_of(source).name}-play-{time.strftime('%Y%m%d-%H%M%S')}"
    candidate, number = base.with_suffix(".jsonl"), 1
    while candidate.exists():
        number += 1
        candidate = base.with_name(f"{base.name}-{number}.jsonl")
    candidate.parent.mkdir(parents=True, exist_ok=True)
    return candidate


def _new_run(source: Path) -> Path:
    """runs/RUN-online-{time} under the current directory (also when `source` is one of the run's
    checkpoints)."""
    base = Path("runs") / f"{_run_of(source).name}-online-{time.strftime('%Y%m%d-%H%M%S')}"
    candidate, number = base, 1
    while candidate.exists():
        number += 1
        candidate = base.with_name(f"{base.name}-{number}")
    return candidate


def _open_new(path: Path, option: str) -> IO[str]:
    """A new file, refused if it exists (a transcript is never written over) or cannot be written."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return path.open("x", encoding="utf-8")
    except FileExistsError:
        raise ConfigError(str(path), option, "exists already: name a new file") from None
    except OSError as error:
        raise ConfigError(str(path), option, f"cannot be written ({error.strerror or error})") from None


def save_run(
    out: Path,
    config: ExperimentConfig,
    domain: Domain,
    seed: int,
    learner: Learner,
    learnt_online: dict[str, Any],
) -> None:
    """A run directory that `hmarl play`, `evaluate` and `simulate --policy` read like a trained one, with
    `learnt_online` (where it came from, what it learnt from) in its run.json."""
    plain: dict[str, Any] = config.as_dict(relative_to=out)
    write_config(out, plain)
    write_run_info(out, plain, seed=seed, episodes=plain["train"]["episodes"], learnt_online=learnt_online)
    learner.save(out, stamp=stamp(config, domain))
