"""Experiment configuration: frozen dataclasses filled from YAML, grouped by component (env, agent, train).

    experiment: quiz_joint_neural
    env: {domain: ../domains/quiz.yaml, sim: ../sim/quiz_users.yaml, users: fixed, max_steps: 200}
    agent:
      kind: neural            # tabular | neural: which group below configures the learner
      nonverbal: joint        # joint | verbal_only | handcoded (+ handcoded: mapping file)
      neural: {hidden: [64], head: factored, lr: 0.001}
    train: {episodes: 10000, seed: 0}

A bad file gets a `ConfigError` naming the file, the key and the value: an unknown key, a value of the wrong type
or out of range. `read_settings` is the one reader of typed, ranged fields; paths in a file are relative to it.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

import yaml

from hmarl.errors import ConfigError, DomainError
from hmarl.learners.neural_config import NeuralConfig
from hmarl.learners.tabular import TabularConfig
from hmarl.yamlio import StrictLoader, load_yaml

NonverbalMode = Literal["joint", "verbal_only", "handcoded"]
LearnerKind = Literal["tabular", "neural"]
Settings = TypeVar("Settings")


@dataclass(frozen=True)
class EnvConfig:
    domain: Path
    """The domain file."""
    sim: Path | None = None
    """The user simulator file (domains without a bound gymnasium environment need one)."""
    users: Literal["fixed", "per_episode"] = "fixed"
    """Keep one user for the whole run (the paper's per-user adaptation) or meet a new one each episode."""
    max_steps: int = 200
    """Cap on primitive steps per episode (a truncation)."""

    def __post_init__(self) -> None:
        if self.max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {self.max_steps}")


@dataclass(frozen=True)
class AgentConfig:
    kind: LearnerKind = "tabular"
    """Which learner: the tabular reference or the neural variant, configured by the group of that name."""
    nonverbal: NonverbalMode = "joint"
    """`joint` learns gestures; `verbal_only` never gestures; `handcoded` takes them from `handcoded`."""
    handcoded: Path | None = None
    """The verbal-action-to-gesture mapping file of the hand-coded baseline."""
    tabular: TabularConfig = field(default_factory=TabularConfig)
    neural: NeuralConfig = field(default_factory=NeuralConfig)

    @property
    def learner(self) -> TabularConfig | NeuralConfig:
        """The settings of the learner `kind` names."""
        return self.tabular if self.kind == "tabular" else self.neural


@dataclass(frozen=True)
class TrainConfig:
    episodes: int = 10_000
    """Episodes to train for."""
    seed: int = 0
    """Seeds the user, the dialogues, exploration and the networks' initial weights."""
    checkpoint_every: int = 1000
    """Episodes between two checkpoints (0: only when training ends or is stopped)."""
    keep_checkpoints: int = 3
    """How many of the latest checkpoints are kept."""
    log_every: int = 50
    """The most episodes aggregated into one TensorBoard point; a shorter run gets a point every episodes / 100
    so that its curves have 100 points, and early points at episodes 1, 2, 4, ... (`hmarl.monitor`)."""

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {self.episodes}")
        if self.seed < 0:
            raise ValueError(f"seed must be at least 0, got {self.seed}")
        if self.checkpoint_every < 0:
            raise ValueError(f"checkpoint_every must be at least 0, got {self.checkpoint_every}")
        if self.keep_checkpoints < 1:
            raise ValueError(f"keep_checkpoints must be at least 1, got {self.keep_checkpoints}")
        if self.log_every < 1:
            raise ValueError(f"log_every must be at least 1, got {self.log_every}")


@dataclass(frozen=True)
class ExperimentConfig:
    name: str
    file: str
    env: EnvConfig
    agent: AgentConfig
    train: TrainConfig

    def as_dict(self, *, relative_to: Path | None = None) -> dict[str, Any]:
        """Plain data in the file's layout, with only the chosen learner's group; paths as text, relative to
        the directory `relative_to` (where the data will be written) if given, else absolute."""

        def plain(value: Any) -> Any:
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
            if isinstance(value, tuple):
                return [plain(item) for item in value]
            if isinstance(value, Path):
                return str(value) if relative_to is None else os.path.relpath(value, relative_to.resolve())
            return value

        agent = plain(self.agent)
        agent.pop("neural" if self.agent.kind == "tabular" else "tabular")
        return {"experiment": self.name, "env": plain(self.env), "agent": agent, "train": plain(self.train)}


def load_experiment(path: str | Path, *, overrides: Sequence[tuple[str, Any, str]] = ()) -> ExperimentConfig:
    """An experiment file, with `overrides` (dotted key, value, where it was given: `--set k=v` say) applied
    over it before it is checked, so that an override is checked exactly as the file is and named if wrong."""
    file = str(path)
    try:
        raw = load_yaml(path)
    except DomainError as error:
        raise ConfigError(error.file, error.key, error.message) from None
    if overrides:
        raw = copy.deepcopy(dict(_mapping(raw, file, "<document>")))
        for key, value, given in overrides:
            _set(raw, key, value, given)
    try:
        return parse_experiment(raw, file=file, base=Path(path).parent)
    except ConfigError as error:
        for key, _, given in overrides:
            if error.key == key or error.key.startswith(f"{key}."):
                raise ConfigError(given, error.key, error.message) from None
        raise


def parse_override(text: str) -> tuple[str, Any]:
    """`key=value` from the command line: a dotted key, and a value read as YAML reads it (3, 0.001, true,
    [64, 64], null, text)."""
    key, equals, value = text.partition("=")
    if not equals or not key or any(not part for part in key.split(".")):
        raise ConfigError("--set", text, "expected key=value with a dotted key, e.g. agent.neural.lr=0.0003")
    try:
        parsed = yaml.load(value, Loader=StrictLoader)
    except yaml.YAMLError:
        parsed = value
    return key, "" if parsed is None and value.strip() == "" else parsed


def _set(raw: dict[str, Any], key: str, value: Any, given: str) -> None:
    parts = key.split(".")
    node = raw
    for depth, part in enumerate(parts[:-1]):
        inner = node.get(part)
        if inner is None:
            inner = node[part] = {}
        if not isinstance(inner, dict):
            raise ConfigError(given, ".".join(parts[: depth + 1]), f"is {inner!r}, not a group of settings")
        node = inner
    node[parts[-1]] = value


def parse_experiment(raw: Any, *, file: str, base: Path) -> ExperimentConfig:
    top = _mapping(raw, file, "<document>")
    _keys(top, {"experiment", "env", "agent", "train"}, file, "")
    if not isinstance(top.get("experiment"), str) or not top["experiment"]:
        raise ConfigError(
            file, "experiment", f"expected the experiment's name, got {top.get('experiment')!r}"
        )
    env_raw = _mapping(top.get("env"), file, "env")
    agent_raw = _mapping(top.get("agent") or {}, file, "agent")
    train_raw = _mapping(top.get("train") or {}, file, "train")

    _keys(env_raw, {f.name for f in dataclasses.fields(EnvConfig)}, file, "env")
    if "domain" not in env_raw:
        raise ConfigError(file, "env.domain", "missing")
    simple_env = {k: v for k, v in env_raw.items() if k in ("users", "max_steps")}
    env = dataclasses.replace(
        read_settings(EnvConfig, simple_env, file=file, key="env", defaults={"domain": Path()}),
        domain=_path(env_raw["domain"], base, file, "env.domain"),
        sim=_path(env_raw["sim"], base, file, "env.sim") if env_raw.get("sim") is not None else None,
    )

    _keys(agent_raw, {f.name for f in dataclasses.fields(AgentConfig)}, file, "agent")
    simple_agent = {k: v for k, v in agent_raw.items() if k in ("kind", "nonverbal")}
    agent = read_settings(AgentConfig, simple_agent, file=file, key="agent")
    handcoded = agent_raw.get("handcoded")
    if agent.nonverbal == "handcoded" and handcoded is None:
        raise ConfigError(
            file, "agent.handcoded", "missing: the hand-coded baseline needs its gesture mapping"
        )
    agent = dataclasses.replace(
        agent,
        handcoded=_path(handcoded, base, file, "agent.handcoded") if handcoded is not None else None,
        tabular=read_settings(TabularConfig, agent_raw.get("tabular"), file=file, key="agent.tabular"),
        neural=read_settings(NeuralConfig, agent_raw.get("neural"), file=file, key="agent.neural"),
    )
    train = read_settings(TrainConfig, train_raw, file=file, key="train")
    return ExperimentConfig(name=top["experiment"], file=file, env=env, agent=agent, train=train)


def read_settings(
    cls: type[Settings],
    raw: Any,
    *,
    file: str,
    key: str,
    defaults: Mapping[str, Any] | None = None,
) -> Settings:
    """A frozen settings dataclass from a YAML mapping: every key must be a field, every value of the field's
    type (numbers, whole numbers, booleans, one of a `Literal`'s values, lists of whole numbers, or null where
    the field allows it), and in the range the class's own checks accept; otherwise a `ConfigError` naming the
    key. `defaults` fills required fields that the caller sets afterwards."""
    given = _mapping({} if raw is None else raw, file, key)
    assert dataclasses.is_dataclass(cls)
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    _keys(given, set(names), file, key)
    base = dict(defaults or {})
    values: dict[str, Any] = {}
    for name, value in given.items():
        where = f"{key}.{name}"
        values[name] = _typed(value, hints[name], file, where)
        try:  # one setting at a time first, so that the error names the key that is out of range
            cls(**{**base, name: values[name]})
        except ValueError as error:
            raise ConfigError(file, where, str(error)) from None
    try:
        return cls(**{**base, **values})
    except ValueError as error:
        raise ConfigError(file, key, str(error)) from None


def _typed(value: Any, hint: Any, file: str, key: str) -> Any:
    """`value` as the annotation `hint` wants it, or a `ConfigError`."""
    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        others = [option for option in options if option is not type(None)]
        if len(others) == 1:
            return _typed(value, others[0], file, key)
    if origin is Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise ConfigError(file, key, f"expected one of {', '.join(map(str, choices))}, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(file, key, f"expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, key, f"expected a whole number, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(file, key, f"expected a number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(file, key, f"expected text, got {value!r}")
        return value
    if origin is tuple and typing.get_args(hint) == (int, ...):
        if not isinstance(value, list) or any(isinstance(v, bool) or not isinstance(v, int) for v in value):
            raise ConfigError(file, key, f"expected a list of whole numbers, got {value!r}")
        return tuple(value)
    raise ConfigError(file, key, f"cannot be set here (got {value!r})")


def _mapping(raw: Any, file: str, key: str) -> Mapping[str, Any]:
    if not isinstance(raw, Mapping):
        raise ConfigError(file, key, f"expected a mapping, got {raw!r}")
    return raw


def _keys(raw: Mapping[str, Any], allowed: set[str], file: str, key: str) -> None:
    for name in raw:
        if name not in allowed:
            where = f"{key}.{name}" if key else str(name)
            raise ConfigError(file, where, f"unknown key (expected one of: {', '.join(sorted(allowed))})")


def _path(raw: Any, base: Path, file: str, key: str) -> Path:
    if not isinstance(raw, str):
        raise ConfigError(file, key, f"expected a file path, got {raw!r}")
    path = (base / raw).resolve()
    if not path.is_file():
        raise ConfigError(file, key, f"no such file {raw!r}")
    return path
