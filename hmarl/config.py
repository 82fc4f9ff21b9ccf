"""Experiment configuration: frozen dataclasses filled from YAML, grouped by component (env, agent, train).

A bad file gets a `DomainError` naming the file, the key and the value. Paths in a file are relative to it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from hmarl.errors import DomainError
from hmarl.learners.tabular import TabularConfig
from hmarl.yamlio import expect_mapping, load_yaml

NonverbalMode = Literal["joint", "verbal_only", "handcoded"]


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


@dataclass(frozen=True)
class AgentConfig:
    kind: Literal["tabular"] = "tabular"
    nonverbal: NonverbalMode = "joint"
    """`joint` learns gestures; `verbal_only` never gestures; `handcoded` takes them from `handcoded`."""
    handcoded: Path | None = None
    """The verbal-action-to-gesture mapping file of the hand-coded baseline."""
    tabular: TabularConfig = field(default_factory=TabularConfig)


@dataclass(frozen=True)
class TrainConfig:
    episodes: int = 10_000
    seed: int = 0


@dataclass(frozen=True)
class ExperimentConfig:
    name: str
    file: str
    env: EnvConfig
    agent: AgentConfig
    train: TrainConfig

    def as_dict(self) -> dict[str, Any]:
        """Plain data (paths as text), for writing beside a run."""

        def plain(value: Any) -> Any:
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
            return str(value) if isinstance(value, Path) else value

        agent = plain(self.agent)
        agent.update(agent.pop("tabular"))  # the file format keeps the learner's settings beside the others
        return {"experiment": self.name, "env": plain(self.env), "agent": agent, "train": plain(self.train)}


def load_experiment(path: str | Path) -> ExperimentConfig:
    file = str(path)
    raw = load_yaml(path)
    return parse_experiment(raw, file=file, base=Path(path).parent)


def parse_experiment(raw: Any, *, file: str, base: Path) -> ExperimentConfig:
    top = expect_mapping(raw, file, "<document>")
    _keys(top, {"experiment", "env", "agent", "train"}, file, "")
    if not isinstance(top.get("experiment"), str):
        raise DomainError(
            file, "experiment", f"expected the experiment's name, got {top.get('experiment')!r}"
        )
    env_raw = expect_mapping(top.get("env"), file, "env")
    agent_raw = expect_mapping(top.get("agent") or {}, file, "agent")
    train_raw = expect_mapping(top.get("train") or {}, file, "train")
    _keys(env_raw, {f.name for f in dataclasses.fields(EnvConfig)}, file, "env")
    tabular_fields = {f.name for f in dataclasses.fields(TabularConfig)}
    _keys(agent_raw, {"kind", "nonverbal", "handcoded"} | tabular_fields, file, "agent")
    _keys(train_raw, {f.name for f in dataclasses.fields(TrainConfig)}, file, "train")

    if "domain" not in env_raw:
        raise DomainError(file, "env.domain", "missing")
    env = EnvConfig(
        domain=_path(env_raw["domain"], base, file, "env.domain"),
        sim=_path(env_raw["sim"], base, file, "env.sim") if env_raw.get("sim") is not None else None,
        users=_choice(env_raw.get("users", "fixed"), ("fixed", "per_episode"), file, "env.users"),
        max_steps=_whole(env_raw.get("max_steps", 200), file, "env.max_steps"),
    )
    nonverbal = _choice(
        agent_raw.get("nonverbal", "joint"), ("joint", "verbal_only", "handcoded"), file, "agent.nonverbal"
    )
    handcoded = agent_raw.get("handcoded")
    if nonverbal == "handcoded" and handcoded is None:
        raise DomainError(
            file, "agent.handcoded", "missing: the hand-coded baseline needs its gesture mapping"
        )
    tabular_raw = {k: v for k, v in agent_raw.items() if k in tabular_fields}
    for key, value in tabular_raw.items():  # one at a time, so that the error names the key
        if key != "alpha_schedule" and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise DomainError(file, f"agent.{key}", f"expected a number, got {value!r}")
        try:
            TabularConfig(**{key: value})
        except ValueError as error:
            raise DomainError(file, f"agent.{key}", str(error)) from None
    tabular = TabularConfig(**tabular_raw)
    agent = AgentConfig(
        kind=_choice(agent_raw.get("kind", "tabular"), ("tabular",), file, "agent.kind"),
        nonverbal=nonverbal,
        handcoded=_path(handcoded, base, file, "agent.handcoded") if handcoded is not None else None,
        tabular=tabular,
    )
    train = TrainConfig(
        episodes=_whole(train_raw.get("episodes", 10_000), file, "train.episodes"),
        seed=_whole(train_raw.get("seed", 0), file, "train.seed", minimum=0),
    )
    return ExperimentConfig(name=top["experiment"], file=file, env=env, agent=agent, train=train)


def _keys(raw: Mapping[str, Any], allowed: set[str], file: str, key: str) -> None:
    for name in raw:
        if name not in allowed:
            where = f"{key}.{name}" if key else str(name)
            raise DomainError(file, where, f"unknown key (expected one of: {', '.join(sorted(allowed))})")


def _path(raw: Any, base: Path, file: str, key: str) -> Path:
    if not isinstance(raw, str):
        raise DomainError(file, key, f"expected a file path, got {raw!r}")
    path = (base / raw).resolve()
    if not path.is_file():
        raise DomainError(file, key, f"no such file {raw!r}")
    return path


def _choice(raw: Any, allowed: tuple[str, ...], file: str, key: str) -> Any:
    if raw not in allowed:
        raise DomainError(file, key, f"expected one of {', '.join(allowed)}, got {raw!r}")
    return raw


def _whole(raw: Any, file: str, key: str, *, minimum: int = 1) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int) or raw < minimum:
        raise DomainError(file, key, f"expected a whole number of at least {minimum}, got {raw!r}")
    return raw
