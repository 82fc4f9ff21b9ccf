"""`hmarl study`: the paper's claim under every reading, with every learner (docs/study.md).

Every named reading of `hmarl.sim.readings.READINGS` is run with every learner of `LEARNERS`, K seeds each, the same
seeds (so the same users) across learners and readings. Each run is an ordinary run directory,
`DIR/runs/{reading}__{learner}__{seed}`, and a study killed at any point continues with `--resume DIR`: finished
runs are kept, the others continue from their last checkpoint (`hmarl.runs.training.continue_together`), and the
result equals the uninterrupted study's. From the runs' episodes.csv files it writes:

- `study.json` and `study.md`: per reading and learner the mean reward over the last 1000 episodes with a 95 %
  interval over seeds, the imitation rate (imitations per exchange) and the reward's components; per reading
  each joint learner's relative gain over verbal-only and over hand-coded gestures of its own kind, with 95 %
  paired-bootstrap intervals, the ratio hand-coded / verbal-only (beside the 1.27 / 1.08 = 1.18 that the paper's
  two numbers imply, a consistency check, never a target, with its interval), and the reading's myopic imitation
  oracle (key `ceiling`): the learnt verbal policy with, at each exchange, the gesture the user is likeliest to
  imitate (`agent.nonverbal: oracle`, tabular). It bounds imitation, not reward;
- `study.png`: per reading, each joint learner's gain over hand-coded with its interval, the oracle's, and the
  paper's +8 % as a line.

With `vary` (`--vary KEY=[V1, V2, ...]`, repeatable) every reading is run at each value of each setting, one
setting varied at a time (`points`): the users' conformity to the hand-coded file, an epsilon, any key an
experiment file or its simulator file (`env.sim_settings`) has. study.md then says, per reading and setting, each
gain over hand-coded at each value and where its mean crosses zero, and `sweep.png` draws it with its 95 % band.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise, product
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.errors import ConfigError, DomainError, combine
from hmarl.experiments import engine
from hmarl.experiments.cluster import RayEngine
from hmarl.experiments.engine import Advance
from hmarl.experiments.plan import Plan, PlanFile, plain
from hmarl.experiments.report import gain_text, pyplot, save_figure
from hmarl.experiments.reproduce import PAPER
from hmarl.experiments.stats import (
    WINDOW,
    Curves,
    imitation_rate,
    learner_summary,
    paired_gain,
    paired_ratio,
)
from hmarl.files import write_json_atomic, write_text_atomic
from hmarl.paths import CONFIGS
from hmarl.reader import Settings, setting
from hmarl.runs.config import ExperimentConfig, load_experiment, parse_override
from hmarl.sim.readings import READINGS

LEARNERS: dict[str, tuple[str, dict[str, Any]]] = {
    "tabular_joint": ("joint_tabular.yaml", {}),
    "tabular_factored": ("factored_tabular.yaml", {}),
    "tabular_verbal_only": ("verbal_only.yaml", {}),
    "tabular_handcoded": ("handcoded.yaml", {}),
    "tabular_population": ("handcoded.yaml", {"agent.nonverbal": "population"}),
    "neural_joint": ("joint_neural.yaml", {}),
    "neural_verbal_only": ("verbal_only_neural.yaml", {}),
    "neural_handcoded": ("handcoded_neural.yaml", {}),
}
"""The study's learners by name: an experiment file `{domain}_{file}` of the study's experiment directory (the
shipped `configs/experiments/` by default, where the Quiz has all seven: `quiz_joint_tabular.yaml`, ...; `hmarl
init` writes four), and settings over it."""
CEILING = ("ceiling", "handcoded.yaml", {"agent.nonverbal": "oracle"})
"""The reading's myopic imitation oracle, run with every reading: the tabular verbal learner with the gesture the
user is likeliest to imitate at each exchange. Its key, `ceiling`, is the name it had when the first studies were
written; it bounds imitation, not reward."""
POPULATION = "tabular_population"
"""The fair fixed baseline: the table's verbal learner with, for each verbal act, the one gesture most likely to
be imitated over the simulator's population (`agent.nonverbal: population`); it knows the users' shared
convention and nothing of the user in front of it."""
JOINT = {"tabular_joint": "tabular", "tabular_factored": "tabular", "neural_joint": "neural"}
"""The joint learners, and the kind whose baselines each is measured against."""
PAPER_RATIO = (100.0 + PAPER["gain_vs_verbal_only"]) / (100.0 + PAPER["gain_vs_handcoded"])
"""Hand-coded / verbal-only as the paper's +27 % and +8 % imply it when all three play one game: 1.18."""


@dataclass(frozen=True)
class StudyPlan(Settings):
    """What a study was asked to do (`study_plan.json`), so that `--resume` continues it as planned."""

    readings: tuple[str, ...] = tuple(READINGS)
    """Names of `hmarl.sim.readings.READINGS`."""
    learners: tuple[str, ...] = tuple(LEARNERS)
    """Names of `LEARNERS` (the myopic imitation oracle runs with every reading besides them)."""
    seeds: tuple[int, ...] = tuple(range(10))
    """Seeds 0..K-1, the same for every reading and learner (so the same users)."""
    episodes: int = setting(10_000, low=1)
    checkpoint_every: int | None = setting(None, low=1)
    """Episodes between two checkpoints of each run (None: the experiment files', 1000)."""
    domain: str = "quiz"
    """The domain's name: the learners' experiment files are `{domain}_{file}` of `LEARNERS`."""
    experiments: str | None = None
    """The directory of those files (None: the shipped `configs/experiments/`)."""
    vary: tuple[str, ...] | None = None
    """Settings varied over lists of values, each `KEY=[V1, V2, ...]` (an experiment's dotted key, as `--set`
    takes it): every reading is run at each value of each, one setting varied at a time (`points`)."""
    grid: bool | None = None
    """With `vary`: every combination of the values instead (a factorial)."""

    def check(self) -> None:
        for kind, names, known in (
            ("reading", self.readings, READINGS),
            ("learner", self.learners, LEARNERS),
        ):
            for name in names:
                if name not in known:
                    raise ValueError(f"unknown {kind} {name!r} (one of: {', '.join(known)})")
            if len(set(names)) != len(names) or not names:
                raise ValueError(f"expected distinct names of {kind}s, got {list(names)!r}")
        if list(self.seeds) != list(range(len(self.seeds))) or not self.seeds:
            raise ValueError(f"expected seeds 0..K-1, got {list(self.seeds)!r}")
        variations(self.vary or ())
        if self.grid and not self.vary:
            raise ValueError("a grid crosses the --vary settings: give at least one")

    def every(self) -> tuple[str, ...]:
        """The planned learners and the myopic imitation oracle."""
        return (*self.learners, CEILING[0])


@dataclass(frozen=True)
class Point:
    """What a study runs every learner under: a reading, or a reading with some settings at given values."""

    name: str
    """The point's name in study.json and its runs' labels: the reading's, or `{reading}~{setting}{i}...`."""
    reading: str
    varied: tuple[tuple[str, Any], ...] = ()
    """The dotted keys set and their values (none: the reading as it is)."""

    def settings(self) -> dict[str, Any]:
        return dict(self.varied)

    def shown(self) -> str:
        return "; ".join(f"{key} = {json.dumps(value)}" for key, value in self.varied)

    def described(self) -> dict[str, Any]:
        """study.json's `varied`: the reading and the settings, and with one setting its key and value."""
        single = {"key": self.varied[0][0], "value": self.varied[0][1]} if len(self.varied) == 1 else {}
        return {"reading": self.reading, "settings": self.settings(), **single}


def variations(vary: Sequence[str]) -> list[tuple[str, list[Any]]]:
    """Each `KEY=[V1, V2, ...]` of `StudyPlan.vary` as the key and its values (a ValueError says what is wrong)."""
    found: list[tuple[str, list[Any]]] = []
    for text in vary:
        try:
            key, values = parse_override(text)
        except ConfigError:
            raise ValueError(
                f"{text!r}: expected KEY=[V1, V2, ...] with a dotted key, e.g. "
                "env.sim_settings.users.conformity=[[0, 0], [0.5, 0.5]]"
            ) from None
        if not isinstance(values, list) or not values:
            raise ValueError(f"{text!r}: the values of {key} are a YAML list, e.g. {key}=[0.1, 0.2]")
        if key in (k for k, _ in found):
            raise ValueError(f"{text!r}: {key} is varied twice")
        found.append((key, values))
    return found


def points(study_plan: StudyPlan) -> list[Point]:
    """The study's points: each reading as it is, or, with `vary`, each reading at each value of each varied
    setting, the others as the reading has them (6 + 3 points for 6 and 3 values, not a grid of 18), or with
    `grid` at every combination of the values (a factorial: 2 x 2 x 2 points for three settings of two)."""
    varied = variations(study_plan.vary or ())
    if not varied:
        return [Point(reading, reading) for reading in study_plan.readings]
    tails = [key.rsplit(".", 1)[-1] for key, _ in varied]
    names = [
        tail if tails.count(tail) == 1 else key.replace(".", "_")
        for (key, _), tail in zip(varied, tails, strict=True)
    ]
    if study_plan.grid:
        return [
            Point(
                reading + "".join(f"~{name}{index}" for name, (index, _) in zip(names, cell, strict=True)),
                reading,
                tuple((key, value) for (key, _), (_, value) in zip(varied, cell, strict=True)),
            )
            for reading in study_plan.readings
            for cell in product(*(list(enumerate(values)) for _, values in varied))
        ]
    return [
        Point(f"{reading}~{name}{index}", reading, ((key, value),))
        for reading in study_plan.readings
        for (key, values), name in zip(varied, names, strict=True)
        for index, value in enumerate(values)
    ]


PLAN = "study_plan.json"
"""What the view was asked to do, so that `--resume` continues it as planned."""
CLOCK = "study_time.json"
"""The study's wall time so far, over every invocation of it (`StudyClock`)."""
PLAN_FILE = PlanFile(
    PLAN,
    "a study directory",
    StudyPlan,
    ("runs", CLOCK, "study.json", "study.md", "study.png", "sweep.png", "learning.png"),
)


class StudyClock:
    """A study's wall time over every invocation of it: what the earlier ones recorded in `CLOCK` (a killed one up
    to its last beat, a few seconds before it died), plus this one's. Beats come with the runs' episodes."""

    def __init__(self, out: Path, *, resume: bool, every: float = 5.0) -> None:
        self.path, self.every = out / CLOCK, every
        self.before = 0.0
        if resume and self.path.is_file():
            self.before = float(json.loads(self.path.read_text(encoding="utf-8"))["wall_seconds"])
        self.started = self.last = time.perf_counter()

    def total(self) -> float:
        return self.before + time.perf_counter() - self.started

    def beat(self, *, now: bool = False) -> None:
        """Record the time so far, at most every `every` seconds (`now`: whatever the time since the last)."""
        if now or time.perf_counter() - self.last >= self.every:
            write_json_atomic(self.path, {"wall_seconds": self.total()})
            self.last = time.perf_counter()


def cannot_run(point: Point, learner: str) -> str | None:
    """Why a learner has no runs at a point (None: it has): the population-fixed gestures are computed for the +1
    of the user's reply, not for a copy of the previous gesture, which depends on the dialogue."""
    settings = LEARNERS.get(learner, ("", {}))[1]
    imitation = point.settings().get("env.reading.imitation", READINGS[point.reading].reading.imitation)
    if settings.get("agent.nonverbal") == "population" and imitation != "reply":
        return "population-fixed gestures are computed for the +1 of the user's reply, not of a copy of the previous gesture"
    return None


def experiment_file(learner: str, *, domain: str = "quiz", experiments: str | None = None) -> Path:
    """The experiment file of one of `LEARNERS` (or the oracle, `ceiling`) for `domain`."""
    file = CEILING[1] if learner == CEILING[0] else LEARNERS[learner][0]
    return (CONFIGS / "experiments" if experiments is None else Path(experiments)) / f"{domain}_{file}"


def skipped(domain: str = "quiz", experiments: str | None = None) -> dict[str, dict[str, str]]:
    """The readings and learners a study of `domain` cannot run, each with why: a reading that rests on a Quiz-only
    file (the gesture-aware Quiz), a learner without its experiment file."""
    readings = {
        name: f"rests on {reading.described()['env.domain']}, the Quiz with the user's last gesture in its state "
        f"(seen_gesture); {domain!r} has no such variant"
        for name, reading in READINGS.items()
        if reading.domain is not None and domain != "quiz"
    }
    shown = "configs/experiments" if experiments is None else experiments
    learners = {
        name: f"no experiment file {shown}/{experiment_file(name, domain=domain, experiments=experiments).name}"
        for name in LEARNERS
        if not experiment_file(name, domain=domain, experiments=experiments).is_file()
    }
    return {kind: found for kind, found in (("readings", readings), ("learners", learners)) if found}


def plan(
    *,
    readings: Sequence[str] | None,
    learners: Sequence[str] | None,
    seeds: int,
    episodes: int,
    checkpoint_every: int | None = None,
    domain: str = "quiz",
    experiments: str | None = None,
    vary: Sequence[str] | None = None,
    grid: bool = False,
) -> StudyPlan:
    """A study's plan, every name checked: the readings and learners (default: all that `domain` can run, its
    experiment files in `experiments`), seeds 0..K-1, and the settings varied (each value checked as the
    experiment files would check it, with every learner, before anything runs)."""
    cannot = skipped(domain, experiments)
    ceiling = experiment_file(CEILING[0], domain=domain, experiments=experiments)
    if not ceiling.is_file():
        raise ConfigError(str(ceiling), "<file>", "missing: the study's imitation oracle and hand-coded baseline run from "
                          f"it (hmarl init writes {domain}_handcoded.yaml)")  # fmt: skip
    for flag, asked, kind in (("--readings", readings, "readings"), ("--learners", learners, "learners")):
        for name in asked or ():
            if name in cannot.get(kind, {}):
                raise ConfigError(
                    "command line", flag, f"{name!r} cannot run on {domain!r}: {cannot[kind][name]}"
                )
    chosen_readings = tuple(readings or (r for r in READINGS if r not in cannot.get("readings", {})))
    chosen_learners = tuple(learners or (n for n in LEARNERS if n not in cannot.get("learners", {})))
    try:  # each on its own, so that the error names its flag
        StudyPlan(readings=chosen_readings)
    except ValueError as error:
        raise ConfigError("command line", "--readings", str(error)) from None
    try:
        StudyPlan(learners=chosen_learners)
    except ValueError as error:
        raise ConfigError("command line", "--learners", str(error)) from None
    if seeds < 1 or episodes < 1:
        raise ConfigError("command line", "--seeds/--episodes", "each must be at least 1")
    if checkpoint_every is not None and checkpoint_every < 1:
        raise ConfigError("command line", "--checkpoint-every", f"must be at least 1, got {checkpoint_every}")
    try:
        StudyPlan(vary=tuple(vary) if vary else None, grid=grid or None)
    except ValueError as error:
        raise ConfigError("command line", "--vary", str(error)) from None
    chosen = StudyPlan(
        chosen_readings,
        chosen_learners,
        tuple(range(seeds)),
        episodes,
        checkpoint_every,
        domain,
        experiments,
        tuple(vary) if vary else None,
        grid or None,
    )
    if vary:
        _check_points(chosen)
    return chosen


def _check_points(study_plan: StudyPlan) -> None:
    """Every varied value with every learner, checked as a run would check it (its experiment, its simulator),
    each mistake named by the `--vary` value that made it."""
    from hmarl.runs.factory import make_env

    for point in points(study_plan):
        for learner in study_plan.every():
            if cannot_run(point, learner) is not None:
                continue
            try:
                config = experiment(point.reading, learner, point=point, domain=study_plan.domain,
                                    experiments=study_plan.experiments)  # fmt: skip
                make_env(config, seed=0)
            except DomainError as error:
                shown = f"{', '.join(f'{k}={json.dumps(v)}' for k, v in point.varied)} ({learner})"
                raise combine(
                    [
                        ConfigError("command line", "--vary", f"{shown}: {m.key}: {m.message}")
                        for m in error.every()
                    ]
                ) from None


def read_plan(out: Path) -> StudyPlan:
    return PLAN_FILE.read(out)


def experiment(
    reading: str,
    learner: str,
    *,
    checkpoint_every: int | None = None,
    domain: str = "quiz",
    experiments: str | None = None,
    point: Point | None = None,
) -> ExperimentConfig:
    """The configuration of one learner (or the oracle, "ceiling") under one reading, named `{reading}.{learner}`, or at
    one `point` of it (its setting over the reading's), named `{point}.{learner}`."""
    settings = CEILING[2] if learner == CEILING[0] else LEARNERS[learner][1]
    given = f"hmarl study (reading {reading})"
    chosen = {**READINGS[reading].overrides(), **settings}
    if checkpoint_every is not None:
        chosen["train.checkpoint_every"] = checkpoint_every
    overrides = [(key, value, given) for key, value in chosen.items()]
    if point is not None:
        overrides += [(key, value, "hmarl study --vary") for key, value in point.settings().items()]
    file = experiment_file(learner, domain=domain, experiments=experiments)
    config = load_experiment(file, overrides=overrides)
    return dataclasses.replace(config, name=f"{reading if point is None else point.name}.{learner}")


def runs_of(study_plan: StudyPlan, out: Path) -> Plan:
    """The study's runs, `DIR/runs/{reading}__{learner}__{seed}`: every reading with every learner and the
    oracle, the neural learners first, so that the longest jobs are spread over every worker rather than
    queued last."""
    order = sorted(study_plan.every(), key=lambda name: not name.startswith("neural"))
    learners = tuple(
        (
            label(point.name, learner),
            experiment(
                point.reading,
                learner,
                checkpoint_every=study_plan.checkpoint_every,
                domain=study_plan.domain,
                experiments=study_plan.experiments,
                point=point if point.varied else None,
            ),
        )
        for learner in order
        for point in points(study_plan)
        if cannot_run(point, learner) is None
    )
    return Plan(out / "runs", learners, study_plan.seeds, study_plan.episodes)


def label(reading: str, learner: str) -> str:
    return f"{reading}__{learner}"


def study(
    study_plan: StudyPlan,
    *,
    out: Path,
    workers: int = 2,
    resume: bool = False,
    progress: Advance | None = None,
    bootstrap: int = 10_000,
    ray: RayEngine | None = None,
) -> dict[str, Any]:
    """Run (or, with `resume`, continue) the study into `out` over `workers` processes (or as Ray tasks, each
    group of seeds `workers` ways) and write its files; its results."""
    if workers < 1:
        raise ConfigError("command line", "--workers", "must be at least 1")
    PLAN_FILE.claim(out, study_plan, resume=resume)
    clock = StudyClock(out, resume=resume)
    clock.beat(now=True)

    def advance(episodes: int) -> None:
        clock.beat()
        if progress is not None:
            progress(episodes)

    runs = runs_of(study_plan, out)
    try:
        engine.run(runs.jobs(workers), workers, advance, out, ray)
    finally:  # stopped (Ctrl-C) or failed: what it ran counts when it is resumed
        clock.beat(now=True)
    results = summarise(runs, study_plan, bootstrap=bootstrap)
    results["wall_seconds"] = clock.total()
    clock.beat(now=True)
    write(results, out)
    return results


def summarise(runs: Plan, study_plan: StudyPlan, *, bootstrap: int = 10_000) -> dict[str, Any]:
    """The study's numbers from its runs' episodes.csv files."""
    window = min(WINDOW, study_plan.episodes)
    readings: dict[str, Any] = {}
    for point in points(study_plan):
        reading = point.reading
        part: dict[str, Any] = {
            "text": READINGS[reading].text,
            "settings": {**READINGS[reading].described(), **point.settings()},
        }
        if point.varied:
            part["varied"] = point.described()
            part["text"] += f"; {point.shown()}"
        measured: dict[str, Any] = {}
        every: dict[str, Curves] = {}
        for learner in study_plan.every():
            why = cannot_run(point, learner)
            if why is not None:
                part.setdefault("skipped", {})[learner] = why
                continue
            curves = every[learner] = runs.curves(label(point.name, learner))
            summary = learner_summary(curves, window)
            measured[learner] = {**summary, "imitation_rate": imitation_rate(curves, window)}
        part["learners"] = measured
        part.update(compared(measured, bootstrap))
        part["trajectory"] = trajectory(every, study_plan.episodes, window, bootstrap)
        readings[point.name] = part
    shown = {key: value for key, value in plain(study_plan).items() if key not in ("vary", "grid") or value}
    results = {
        "plan": shown,
        "window": window,
        "paper": {**PAPER, "ratio_handcoded_over_verbal_only": PAPER_RATIO},
        "readings": readings,
    }
    cannot = skipped(study_plan.domain, study_plan.experiments)
    if cannot:
        results["skipped"] = cannot
    return results


TRAJECTORY_POINTS = 20
"""Where along training a study measures its comparisons again (`trajectory`)."""


def _against_handcoded() -> list[tuple[str, str]]:
    """Each learner measured against hand-coded gestures, and the hand-coded learner of its kind."""
    return [*((joint, f"{kind}_handcoded") for joint, kind in JOINT.items()),
            (CEILING[0], "tabular_handcoded"), (POPULATION, "tabular_handcoded")]  # fmt: skip


def trajectory(curves: dict[str, Curves], episodes: int, window: int, bootstrap: int) -> dict[str, Any]:
    """How the comparisons went over training (is a gap slow learning, or where it ends?): at 20 evenly spaced
    episodes, the last the runs' end, each learner's mean reward over the `window` episodes before it (the mean
    over seeds), and each joint learner's, the oracle's and the population-fixed gestures' gain over hand-coded
    of their kind with 95 % paired-bootstrap intervals (at the end, the study's own gains)."""
    ends = sorted({int(end) for end in np.rint(np.linspace(window, episodes, TRAJECTORY_POINTS))})
    per_seed = {
        name: np.array([[c["reward"][end - window : end].mean() for c in runs] for end in ends])
        for name, runs in curves.items()
    }
    gains: dict[str, Any] = {}
    for mark, baseline in _against_handcoded():
        if mark in per_seed and baseline in per_seed:
            found = [
                paired_gain(per_seed[mark][i], per_seed[baseline][i], bootstrap) for i in range(len(ends))
            ]
            gains[mark] = {"value": [g["value"] for g in found], "interval": [g["interval"] for g in found]}
    return {
        "episodes": ends,
        "mean_reward": {name: [float(v) for v in means.mean(axis=1)] for name, means in per_seed.items()},
        "gain_vs_handcoded": gains,
    }


def compared(learners: dict[str, Any], bootstrap: int = 10_000) -> dict[str, Any]:
    """A reading's comparisons from its learners' per-seed means (`learner_summary`'s `seeds`, the same numbers
    the runs give, so a merge of parts computes what one study would): each joint learner's gains over the
    baselines of its kind, the oracle's and the population-fixed gestures' over hand-coded, the ratio
    hand-coded / verbal-only and its interval."""
    finals = {name: np.array(row["seeds"]) for name, row in learners.items()}
    gains: dict[str, Any] = {}
    for joint, kind in JOINT.items():
        if joint not in finals:
            continue
        for baseline in ("verbal_only", "handcoded", "population"):
            other = f"{kind}_{baseline}"
            if other in finals:
                gains.setdefault(joint, {})[f"vs_{baseline}"] = paired_gain(
                    finals[joint], finals[other], bootstrap
                )
    for other in (CEILING[0], POPULATION):
        if other in finals and "tabular_handcoded" in finals:
            gains[other] = {
                "vs_handcoded": paired_gain(finals[other], finals["tabular_handcoded"], bootstrap)
            }
    ratio = {
        kind: float(finals[f"{kind}_handcoded"].mean() / finals[f"{kind}_verbal_only"].mean())
        for kind in ("tabular", "neural")
        if f"{kind}_handcoded" in finals and f"{kind}_verbal_only" in finals
    }
    return {
        "gains": gains,
        "ratio_handcoded_over_verbal_only": ratio,
        "ratio_interval": ratio_intervals(learners, bootstrap),
    }


def ratio_intervals(learners: dict[str, Any], bootstrap: int = 10_000) -> dict[str, Any]:
    """Per kind, hand-coded / verbal-only with its 95 % paired-bootstrap interval, from the learners' per-seed
    means (so that a study written before the interval existed gets it in a merge, from its own numbers)."""
    return {
        kind: paired_ratio(
            np.array(learners[f"{kind}_handcoded"]["seeds"]),
            np.array(learners[f"{kind}_verbal_only"]["seeds"]),
            bootstrap,
        )
        for kind in ("tabular", "neural")
        if f"{kind}_handcoded" in learners and f"{kind}_verbal_only" in learners
    }


def _read_results(source: Path) -> tuple[Path, dict[str, Any]]:
    """A finished study's study.json (`source` is its directory or the file) and the file's path."""
    file = source / "study.json" if source.is_dir() else source
    try:
        results = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(str(source), "--merge", "holds no study.json: is the study finished?") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ConfigError(str(file), "<file>", f"not a study's results ({error})") from None
    if not isinstance(results, dict):
        raise ConfigError(str(file), "<file>", "not a study's results (not an object)")
    for key, kind in (("plan", dict), ("readings", dict), ("window", int)):
        if not isinstance(results.get(key), kind):
            raise ConfigError(str(file), key, f"missing or not a {kind.__name__}: not a study's results")
    for key in ("seeds", "episodes", "learners"):
        if key not in results["plan"]:
            raise ConfigError(str(file), f"plan.{key}", "missing: not a study's results")
    return file, results


def _joined(earlier: tuple[Path, Any], later: tuple[Path, Any]) -> Any:
    """One reading of two studies that ran different learners under it (the same reading, the same seeds): their
    learners together, and every comparison computed anew from the per-seed means, as one study would. A learner
    both ran (the oracle, which runs with every study) must have the same numbers in both."""
    (first_file, first), (file, part) = earlier, later
    for key in ("text", "settings", "varied"):
        if first.get(key) != part.get(key):
            raise ConfigError(str(file), f"readings.{key}", f"{part.get(key)!r} differs from {first.get(key)!r} "
                              f"in {first_file}: not the same reading")  # fmt: skip
    for name in sorted(set(first["learners"]) & set(part["learners"])):  # the oracle runs with every study
        if name != CEILING[0]:
            raise ConfigError(str(file), "readings", f"{name} under {part['text']!r} also ran in {first_file}: "
                              "merge each learner's runs once")  # fmt: skip
        if first["learners"][name] != part["learners"][name]:
            raise ConfigError(str(file), f"readings.learners.{name}", f"differs from its runs in {first_file}: "
                              "a learner run twice must give the same numbers (the same seeds)")  # fmt: skip
    every = [*LEARNERS, CEILING[0]]
    learners = {**first["learners"], **part["learners"]}
    learners = {
        name: learners[name]
        for name in sorted(learners, key=lambda n: every.index(n) if n in every else len(every))
    }
    joined = {key: value for key, value in first.items() if key in ("text", "settings", "varied")}
    skipped = {**first.get("skipped", {}), **part.get("skipped", {})}
    return {**joined, "learners": learners, **compared(learners), **({"skipped": skipped} if skipped else {})}


def merge(sources: Sequence[Path]) -> dict[str, Any]:
    """One study's results from finished studies (each a study directory or its study.json), every reading from
    one of them, or from several that ran different learners under it (`_joined`): the results a study of all
    their readings and learners gives (each reading's numbers depend only on its own runs), except
    `wall_seconds`, their sum. Their seeds, episodes and window must agree."""
    if not sources:
        raise ConfigError("command line", "--merge", "name at least one study")
    found = [_read_results(source) for source in sources]
    first_file, first = found[0]
    readings: dict[str, tuple[Path, Any]] = {}
    for file, results in found:
        for key, value, expected in (
            ("plan.seeds", results["plan"]["seeds"], first["plan"]["seeds"]),
            ("plan.episodes", results["plan"]["episodes"], first["plan"]["episodes"]),
            ("window", results["window"], first["window"]),
            ("plan.domain", results["plan"].get("domain", "quiz"), first["plan"].get("domain", "quiz")),
        ):
            if value != expected:
                raise ConfigError(str(file), key, f"{value!r} differs from {expected!r} in {first_file}")
        for reading, part in results["readings"].items():
            if reading in readings:
                part = _joined(readings[reading], (file, part))
            elif "ratio_interval" not in part:
                part = {**part, "ratio_interval": ratio_intervals(part["learners"])}
            readings[reading] = (file, part)
    known = list(READINGS)
    order = sorted(readings, key=lambda name: known.index(name) if name in known else len(known))
    learners = {name for _, results in found for name in results["plan"]["learners"]}
    every = list(LEARNERS)
    intervals = {results["plan"].get("checkpoint_every") for _, results in found}
    varied = list(dict.fromkeys(text for _, results in found for text in results["plan"].get("vary") or ()))
    return {
        "plan": {
            "readings": order,
            "learners": sorted(learners, key=lambda name: every.index(name) if name in every else len(every)),
            "seeds": first["plan"]["seeds"],
            "episodes": first["plan"]["episodes"],
            "checkpoint_every": intervals.pop() if len(intervals) == 1 else None,
            **{key: first["plan"][key] for key in ("domain", "experiments") if key in first["plan"]},
            **({"vary": varied} if varied else {}),
        },
        "window": first["window"],
        "paper": first["paper"],
        "readings": {reading: readings[reading][1] for reading in order},
        **({"skipped": first["skipped"]} if "skipped" in first else {}),
        "wall_seconds": sum(float(results.get("wall_seconds", 0.0)) for _, results in found),
        "merged": [
            {"readings": list(results["readings"]), "wall_seconds": results.get("wall_seconds")}
            for _, results in found
        ],
    }


def write(results: dict[str, Any], out: Path) -> None:
    """study.json, study.md and study.png of `results` into `out`, each written whole or not at all."""
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "study.json", results)
    write_text_atomic(out / "study.md", markdown(results))
    if any("key" not in part.get("varied", {}) for part in results["readings"].values()):
        figure(results, out / "study.png")
    if sweeps(results):
        sweep_figure(results, out / "sweep.png")
    if any("trajectory" in part for part in results["readings"].values()):
        learning_figure(results, out / "learning.png")


def _quiz(results: dict[str, Any]) -> bool:
    """Whether a study is of the Quiz, whose gains the paper's +27 % and +8 % are a reference for."""
    return bool(results["plan"].get("domain", "quiz") == "quiz")


def markdown(results: dict[str, Any]) -> str:
    study_plan, window = results["plan"], results["window"]
    quiz = _quiz(results)
    paper = (" paper |", "---|") if quiz else ("", "")
    population = any(
        "vs_population" in g for part in results["readings"].values() for g in part["gains"].values()
    )
    fair = (" over population-fixed |", "---|") if population else ("", "")
    lines = [
        f"# The study{'' if quiz else ' of ' + study_plan['domain']}: "
        f"{len(study_plan['readings'])} readings x {len(study_plan['learners'])} learners (and the "
        f"myopic imitation oracle) x {len(study_plan['seeds'])} seeds x {study_plan['episodes']} episodes",
        "",
        f"Mean reward over the last {window} episodes, 95 % interval over seeds; imitations per exchange; gains "
        "with 95 % paired-bootstrap intervals over seeds (the same seeds, so the same users, for every learner).",
        "",
        "## Gains of learnt coordination",
        "",
        "| reading | learner | over verbal-only | over hand-coded |" + fair[0] + paper[0],
        "|---|---|---|---|" + fair[1] + paper[1],
    ]
    for reading, part in results["readings"].items():
        for learner, gain in part["gains"].items():
            lines.append(
                f"| {reading} | {_MARKS.get(learner, learner)} | {gain_text(gain.get('vs_verbal_only'))} | "
                f"{gain_text(gain.get('vs_handcoded'))} |"
                + (f" {gain_text(gain.get('vs_population'))} |" if fair[0] else "")
                + (" +27 % / +8 % |" if quiz else "")
            )
    implied = results["paper"]["ratio_handcoded_over_verbal_only"]
    lines += [
        "",
        "## Consistency: hand-coded / verbal-only"
        + (f" (the paper's numbers imply {implied:.2f})" if quiz else ""),
        "",
        "| reading | tabular | neural |",
        "|---|---|---|",
    ]
    for reading, part in results["readings"].items():
        ratio = part["ratio_handcoded_over_verbal_only"]
        spans = part.get("ratio_interval", {})
        cells = [
            (f"{ratio[kind]:.2f}" + (f" ({spans[kind]['interval'][0]:.2f} to {spans[kind]['interval'][1]:.2f})"
                                     if spans.get(kind, {}).get("interval") else ""))
            if kind in ratio else ""
            for kind in ("tabular", "neural")
        ]  # fmt: skip
        lines.append(f"| {reading} | {' | '.join(cells)} |")
    lines += ["", "(95 % paired-bootstrap intervals over seeds.)"]
    lines += _sweep_lines(results)
    lines += _factorial_lines(results)
    lines += _trajectory_lines(results)
    first = next(iter(results["readings"].values()))["learners"]
    names = list(next(iter(first.values()))["components"])
    lines += [
        "",
        "## Every learner",
        "",
        "| reading | learner | mean reward | 95 % CI | imitations per exchange | " + " | ".join(names) + " |",
        "|---|---|---|---|---|" + "---|" * len(names),
    ]
    for reading, part in results["readings"].items():
        for learner, row in part["learners"].items():
            spread = "(one seed)" if row["ci95"] is None else f"+- {row['ci95']:.2f}"
            parts = " | ".join(f"{row['components'][c]['mean']:+.2f}" for c in names)
            lines.append(
                f"| {reading} | {_MARKS.get(learner, learner)} | {row['mean']:.2f} | {spread} | {row['imitation_rate']:.3f} | {parts} |"
            )
    lines += ["", "## The readings", ""]
    for reading, part in results["readings"].items():
        settings = ", ".join(f"{k.removeprefix('env.')}={v}" for k, v in part["settings"].items())
        not_run = "".join(
            f" Not run: {_MARKS.get(n, n)} ({why})." for n, why in part.get("skipped", {}).items()
        )
        lines.append(f"- `{reading}`: {part['text']} ({settings}).{not_run}")
    for kind, found in results.get("skipped", {}).items():
        lines += [
            "",
            f"Skipped {kind}: " + "; ".join(f"`{name}` ({why})" for name, why in found.items()) + ".",
        ]
    if "merged" in results:
        lines += ["", "Merged from studies of " + "; ".join(
            f"{', '.join(part['readings'])} ({part['wall_seconds']:.0f} s)"
            if part["wall_seconds"] is not None else ", ".join(part["readings"])
            for part in results["merged"]
        ) + "."]  # fmt: skip
    if "wall_seconds" in results:
        lines += ["", f"{results['wall_seconds']:.0f} s."]
    return "\n".join(lines) + "\n"


def sweeps(results: dict[str, Any]) -> dict[tuple[str, str], list[tuple[str, Any]]]:
    """The varied points of a study, by reading and key, in their order: each point's name and value."""
    found: dict[tuple[str, str], list[tuple[str, Any]]] = {}
    for name, part in results["readings"].items():
        varied = part.get("varied")
        if varied is not None and "key" in varied:
            found.setdefault((varied["reading"], varied["key"]), []).append((name, varied["value"]))
    return found


def abscissa(value: Any) -> float | None:
    """Where a varied value lies on a sweep's axis: a number as it is, a range [low, high] at its middle (the
    range [c, c], every user at c, at c); None for what is no number."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if (
        isinstance(value, list)
        and value
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        return float(np.mean(value))
    return None


def crossings(xs: Sequence[float], ys: Sequence[float]) -> list[float]:
    """Where a piecewise-linear curve through the points crosses zero (a point on zero counts once)."""
    found: list[float] = []
    for (x0, y0), (x1, y1) in pairwise(zip(xs, ys, strict=True)):
        if y0 == 0.0:
            found.append(x0)
        elif y0 * y1 < 0.0:
            found.append(x0 + (x1 - x0) * y0 / (y0 - y1))
    if ys and ys[-1] == 0.0:
        found.append(xs[-1])
    return found


def _sweep_lines(results: dict[str, Any]) -> list[str]:
    """study.md's part on the varied settings: per reading and key, each joint learner's and the oracle's gain
    over hand-coded at each value, and where the curve of each learner's gains crosses zero."""
    lines: list[str] = []
    for (reading, key), found in sweeps(results).items():
        marks = [
            m for m in (*JOINT, CEILING[0]) if any(m in results["readings"][n]["gains"] for n, _ in found)
        ]
        lines += [
            "",
            f"## {reading}, {key} varied: gain over hand-coded",
            "",
            f"| {key} | " + " | ".join(_MARKS.get(m, m) for m in marks) + " |",
            "|---|" + "---|" * len(marks),
        ]
        for name, value in found:
            gains = results["readings"][name]["gains"]
            cells = [gain_text(gains.get(m, {}).get("vs_handcoded")) for m in marks]
            lines.append(f"| {json.dumps(value)} | " + " | ".join(cells) + " |")
        where = []
        for mark in marks:
            points_ = [(abscissa(v), results["readings"][n]["gains"].get(mark, {}).get("vs_handcoded"))
                       for n, v in found]  # fmt: skip
            shown = [(x, g["value"]) for x, g in points_ if x is not None and g is not None]
            if len(shown) < 2 or len(shown) < len(points_):
                continue
            shown.sort()
            at = crossings([x for x, _ in shown], [y for _, y in shown])
            where.append(
                f"{_MARKS.get(mark, mark)}: "
                + (", ".join(f"{x:.2f}" for x in at) if at else "does not cross zero in this range")
            )
        if where:
            lines += [
                "",
                "Where the mean gain crosses zero (linear between the points): " + "; ".join(where) + ".",
            ]
    return lines


def factorials(
    results: dict[str, Any],
) -> dict[tuple[str, tuple[str, ...]], list[tuple[str, dict[str, Any]]]]:
    """The cells of a study's grids, by reading and the keys crossed, in their order: each cell's name and
    settings."""
    found: dict[tuple[str, tuple[str, ...]], list[tuple[str, dict[str, Any]]]] = {}
    for name, part in results["readings"].items():
        varied = part.get("varied")
        if varied is not None and len(varied.get("settings", {})) > 1:
            key = (varied["reading"], tuple(varied["settings"]))
            found.setdefault(key, []).append((name, varied["settings"]))
    return found


def main_effects(cells: Sequence[tuple[dict[str, Any], float]]) -> dict[str, list[tuple[Any, float]]]:
    """Per factor, each of its values with the mean, over the cells at that value, of a measure (a gain): a
    factorial's main effects (the other factors averaged over)."""
    effects: dict[str, list[tuple[Any, float]]] = {}
    for key in cells[0][0] if cells else ():
        values: list[Any] = []
        for settings, _ in cells:
            if settings[key] not in values:
                values.append(settings[key])
        effects[key] = [
            (value, float(np.mean([measure for settings, measure in cells if settings[key] == value])))
            for value in values
        ]
    return effects


def _factorial_lines(results: dict[str, Any]) -> list[str]:
    """study.md's part on a grid: each cell's gains over hand-coded, and each factor's main effect on them."""
    lines: list[str] = []
    for (reading, keys), cells in factorials(results).items():
        gains_of = {name: results["readings"][name]["gains"] for name, _ in cells}
        marks = [m for m in (*JOINT, CEILING[0], POPULATION) if any(m in g for g in gains_of.values())]
        lines += [
            "",
            f"## {reading}, a factorial of {' x '.join(keys)}: gain over hand-coded",
            "",
            "| " + " | ".join(keys) + " | " + " | ".join(_MARKS.get(m, m) for m in marks) + " |",
            "|" + "---|" * (len(keys) + len(marks)),
        ]
        for name, settings in cells:
            shown = [json.dumps(settings[key]) for key in keys]
            gains = [gain_text(gains_of[name].get(m, {}).get("vs_handcoded")) for m in marks]
            lines.append("| " + " | ".join([*shown, *gains]) + " |")
        lines += [
            "",
            "Main effects (the mean gain over the cells at each value, the other factors averaged over):",
        ]
        for mark in marks:
            measured = [(settings, gains_of[name][mark]["vs_handcoded"]["value"]) for name, settings in cells
                        if "vs_handcoded" in gains_of[name].get(mark, {})]  # fmt: skip
            if len(measured) < len(cells):
                continue
            effects = main_effects(measured)
            said = "; ".join(
                f"{key.rsplit('.', 1)[-1]} " + " -> ".join(f"{json.dumps(v)} {m:+.1f} %" for v, m in levels)
                for key, levels in effects.items()
            )
            lines.append(f"- {_MARKS.get(mark, mark)}: {said}.")
    return lines


def _trajectory_lines(results: dict[str, Any]) -> list[str]:
    """study.md's part on the gains along training: each over hand-coded at the first, middle and last point."""
    tracks = [
        (name, part["trajectory"]) for name, part in results["readings"].items() if "trajectory" in part
    ]
    if not tracks or len(tracks[0][1]["episodes"]) < 3:
        return []
    ends = tracks[0][1]["episodes"]
    picks = [0, len(ends) // 2, len(ends) - 1]
    window = results["window"]
    lines = [
        "",
        f"## Along training: gain over hand-coded over the {window} episodes before (learning.png)",
        "",
        "| reading | learner | " + " | ".join(f"episode {ends[i]}" for i in picks) + " |",
        "|---|---|" + "---|" * len(picks),
    ]
    for name, track in tracks:
        for mark, gain in track["gain_vs_handcoded"].items():
            cells = [gain_text({"value": gain["value"][i], "interval": gain["interval"][i]}) for i in picks]
            lines.append(f"| {name} | {_MARKS.get(mark, mark)} | " + " | ".join(cells) + " |")
    return lines


_MARKS = {CEILING[0]: "myopic imitation oracle", POPULATION: "population-fixed gestures"}
"""How the report names a learner where its key is not its name: the oracle's key, `ceiling`, is the name it had
when the first studies were written (it bounds imitation, not reward: docs/study.md)."""


def figure(results: dict[str, Any], path: Path, *, title: str | None = None) -> None:
    """`study.png`: per reading, each joint learner's gain over hand-coded gestures with its interval, and the
    oracle's; `title` replaces the one the plan gives."""
    plt = pyplot()
    readings = list(results["readings"])
    marks = [*JOINT, "ceiling", POPULATION]
    styles = {
        "tabular_joint": ("tab:red", "x"),
        "tabular_factored": ("tab:orange", "s"),
        "neural_joint": ("tab:purple", "o"),
        "ceiling": ("black", "_"),
        POPULATION: ("tab:blue", "D"),
    }
    figure_, axes = plt.subplots(figsize=(max(6.0, 1.6 * len(readings) + 2), 4.5), dpi=120)
    shown = [m for m in marks if any(m in results["readings"][r]["gains"] for r in readings)]
    for number, mark in enumerate(shown):
        offset = (number - (len(shown) - 1) / 2) * 0.15
        xs, ys, low, high = [], [], [], []
        for x, reading in enumerate(readings):
            gain = results["readings"][reading]["gains"].get(mark, {}).get("vs_handcoded")
            if gain is None:
                continue
            xs.append(x + offset)
            ys.append(gain["value"])
            interval = gain["interval"] or [gain["value"], gain["value"]]
            low.append(gain["value"] - interval[0])
            high.append(interval[1] - gain["value"])
        color, marker = styles[mark]
        label = _MARKS.get(mark, mark.replace("_", " "))
        axes.errorbar(xs, ys, yerr=[low, high], fmt=marker, color=color, capsize=3, label=label, markersize=7)
    if _quiz(results):
        axes.axhline(
            PAPER["gain_vs_handcoded"], color="tab:green", linestyle="--", linewidth=1, label="paper: +8 %"
        )
    axes.axhline(0.0, color="grey", linewidth=0.8)
    axes.set_xticks(range(len(readings)), readings)
    axes.set_ylabel("gain over hand-coded gestures (%)")
    seeds, episodes = len(results["plan"]["seeds"]), results["plan"]["episodes"]
    axes.set_title(
        title
        or f"Learnt coordination against hand-coded gestures, per reading ({seeds} seeds x {episodes} episodes)"
        + ("" if _quiz(results) else f", {results['plan']['domain']}"),
        fontsize=9,
    )
    axes.legend(fontsize=7, loc="best")
    axes.grid(alpha=0.3, axis="y")
    figure_.tight_layout()
    save_figure(figure_, path)


def sweep_figure(results: dict[str, Any], path: Path) -> None:
    """`sweep.png`: per reading and varied key, each joint learner's gain over hand-coded against the value,
    with its 95 % interval as a band, and the myopic imitation oracle's."""
    plt = pyplot()
    found = sweeps(results)
    colors = {"tabular_joint": "tab:red", "tabular_factored": "tab:orange", "neural_joint": "tab:purple",
              CEILING[0]: "black"}  # fmt: skip
    figure_, axes = plt.subplots(1, len(found), figsize=(5.0 * len(found), 4.0), dpi=120, squeeze=False)
    for axis, ((reading, key), named) in zip(axes[0], found.items(), strict=True):
        numeric = all(abscissa(value) is not None for _, value in named)
        for mark, color in colors.items():
            shown = []
            for index, (name, value) in enumerate(named):
                gain = results["readings"][name]["gains"].get(mark, {}).get("vs_handcoded")
                if gain is not None:
                    x = abscissa(value) if numeric else float(index)
                    interval = gain["interval"] or [gain["value"], gain["value"]]
                    shown.append((x, gain["value"], interval[0], interval[1]))
            if not shown:
                continue
            shown.sort()
            xs, ys, low, high = (list(column) for column in zip(*shown, strict=True))
            axis.plot(xs, ys, marker="o", color=color, label=_MARKS.get(mark, mark.replace("_", " ")))
            axis.fill_between(xs, low, high, color=color, alpha=0.15)
        axis.axhline(0.0, color="grey", linewidth=0.8)
        if not numeric:
            axis.set_xticks(range(len(named)), [json.dumps(value) for _, value in named], fontsize=7)
        axis.set_xlabel(key + (" (a range at its middle)" if numeric else ""), fontsize=8)
        axis.set_ylabel("gain over hand-coded gestures (%)")
        axis.set_title(f"{reading}: {key.rsplit('.', 1)[-1]} varied", fontsize=9)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc="best")
    seeds, episodes = len(results["plan"]["seeds"]), results["plan"]["episodes"]
    figure_.suptitle(
        f"Where learnt coordination wins ({seeds} seeds x {episodes} episodes, 95 % bands)", fontsize=9
    )
    figure_.tight_layout()
    save_figure(figure_, path)


def learning_figure(results: dict[str, Any], path: Path) -> None:
    """`learning.png`: per reading (or point), each gain over hand-coded along training, over the window of
    episodes before each point, with its 95 % band: whether a gap closes with more episodes or stays."""
    plt = pyplot()
    parts = [(name, part["trajectory"]) for name, part in results["readings"].items() if "trajectory" in part]
    columns = min(3, len(parts))
    rows = -(-len(parts) // columns)
    figure_, axes = plt.subplots(rows, columns, figsize=(4.6 * columns, 3.4 * rows), dpi=110, squeeze=False)
    colors = {"tabular_joint": "tab:red", "tabular_factored": "tab:orange", "neural_joint": "tab:purple",
              CEILING[0]: "black", POPULATION: "tab:blue"}  # fmt: skip
    for axis, (name, track) in zip(axes.flat, parts, strict=False):
        for mark, gain in track["gain_vs_handcoded"].items():
            low = [v if i is None else i[0] for v, i in zip(gain["value"], gain["interval"], strict=True)]
            high = [v if i is None else i[1] for v, i in zip(gain["value"], gain["interval"], strict=True)]
            color = colors.get(mark, "grey")
            axis.plot(
                track["episodes"], gain["value"], color=color, label=_MARKS.get(mark, mark.replace("_", " "))
            )
            axis.fill_between(track["episodes"], low, high, color=color, alpha=0.15)
        axis.axhline(0.0, color="grey", linewidth=0.8)
        axis.set_title(name, fontsize=9)
        axis.set_xlabel("episodes", fontsize=8)
        axis.set_ylabel("gain over hand-coded (%)", fontsize=8)
        axis.grid(alpha=0.3)
    for axis in list(axes.flat)[len(parts) :]:
        axis.set_visible(False)
    axes.flat[0].legend(fontsize=7, loc="best")
    window = results["window"]
    figure_.suptitle(f"Gains along training, each over the {window} episodes before (95 % bands)", fontsize=9)
    figure_.tight_layout()
    save_figure(figure_, path)
