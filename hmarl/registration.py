"""A pre-registered plan (docs/study.md, "A pre-registered confirmation"): what will be run, which hypotheses
it tests and how, fixed in a file committed before any of its runs.

One schema for every confirmatory analysis of hmarl, a simulated study's (`hmarl study --plan`) as a user
study's: a title, the runs (`run`, the command's own settings), the hypotheses, each directional (`greater`,
`less`: a one-sided paired test) or of equivalence within a margin (TOST), the families of hypotheses whose
p-values are adjusted together, the level, the multiplicity rule and the stopping rule.
`read_registration` reads and checks a file; `committed` refuses one that git does not hold as it is on disk,
and says which commit holds it and its sha256, which the results record (`Registration.record`). `confirm`
tests the hypotheses on the paired numbers the runs gave.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import subprocess
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hmarl.errors import ConfigError
from hmarl.reader import Reader, Settings, setting
from hmarl.stats import MARGIN, bonferroni, holm, one_sided, tost_p
from hmarl.yamlio import load_yaml


@dataclass(frozen=True)
class Hypothesis(Settings):
    """One hypothesis: `compare`'s first against its second (two learners, or a user study's two
    conditions), under `under` (a reading; a user study's measure), paired by seed (or participant)."""

    claim: str
    """The hypothesis in words."""
    kind: Literal["greater", "less", "equivalent"]
    """`greater` or `less`: the first's mean above (below) the second's, tested one-sided; `equivalent`: the
    relative gain within ±`margin` %, tested by TOST."""
    compare: tuple[str, ...]
    under: str
    test: Literal["paired_t", "wilcoxon", "tost"] = "paired_t"
    """`paired_t` or `wilcoxon` for a directional hypothesis, `tost` (the percentile bootstrap's,
    `hmarl.stats.tost_p`) for equivalence."""
    margin: float = setting(MARGIN, low=0, open_low=True)
    """The equivalence margin, in percent of the second's mean."""

    def check(self) -> None:
        if len(self.compare) != 2 or self.compare[0] == self.compare[1]:
            raise ValueError(f"compare names two different things, got {list(self.compare)!r}")
        if (self.kind == "equivalent") != (self.test == "tost"):
            raise ValueError(f"a hypothesis of kind {self.kind!r} is not tested by {self.test!r}")


@dataclass(frozen=True)
class Rules(Settings):
    """The plan's scalar settings: its title, when it was registered, the level and the rules."""

    title: str
    registered: str
    """The date it was written and committed, as text."""
    stopping: str
    """The stopping rule in words (a confirmation's: none, every planned seed runs)."""
    alpha: float = setting(0.05, low=0, high=1, open_low=True, open_high=True)
    multiplicity: Literal["holm", "bonferroni", "none"] = "holm"
    """The adjustment within each family."""


@dataclass(frozen=True)
class Registration:
    """A plan file as read (`read_registration`)."""

    file: Path
    rules: Rules
    run: Mapping[str, Any]
    """The runs, as the command's settings (`hmarl study`'s: readings, learners, seeds, episodes, ...)."""
    hypotheses: dict[str, Hypothesis]
    families: dict[str, tuple[str, ...]]
    sha256: str
    record: dict[str, Any] = field(default_factory=dict)
    """Where git holds it (`committed`): its path in the repository, the commit that last changed it and the
    commit the run started from."""


def read_registration(path: str | Path) -> Registration:
    """A plan file, every key checked (a `ConfigError` names the file, the key and the value)."""
    path = Path(path)
    reader = Reader(str(path), error=ConfigError)
    if not path.is_file():
        raise reader.fail("<file>", "no such plan file")
    data = path.read_bytes()
    raw = reader.mapping(load_yaml(path), "<document>")
    parts = ("run", "hypotheses", "families")
    reader.required(raw, (*parts, "title", "registered", "stopping"), "")
    reader.keys(raw, (*parts, "title", "registered", "stopping", "alpha", "multiplicity"), "")
    rules = reader.settings(Rules, {k: v for k, v in raw.items() if k not in parts}, "")
    run = dict(reader.mapping(raw["run"], "run"))
    hypotheses = {
        str(name): reader.settings(Hypothesis, value, f"hypotheses.{name}")
        for name, value in reader.mapping(raw["hypotheses"], "hypotheses").items()
    }
    families: dict[str, tuple[str, ...]] = {}
    placed: dict[str, str] = {}
    for name, members in reader.mapping(raw["families"], "families").items():
        key = f"families.{name}"
        found = tuple(str(member) for member in reader.listing(members, key))
        for member in found:
            reader.known(member, hypotheses, key, "hypothesis")
            if member in placed:
                raise reader.fail(key, f"{member!r} is in family {placed[member]!r} already")
            placed[member] = str(name)
        families[str(name)] = found
    unplaced = [name for name in hypotheses if name not in placed]
    if unplaced:
        raise reader.fail("families", f"every hypothesis is in a family: {', '.join(unplaced)} in none")
    return Registration(path, rules, run, hypotheses, families, hashlib.sha256(data).hexdigest())


def committed(registration: Registration) -> Registration:
    """The registration with its `record`, once git is found to hold the file as it is on disk: refused (a
    `ConfigError`) where the file is outside a repository, not committed, or changed since its commit."""
    file = registration.file.resolve()
    reader = Reader(str(registration.file), error=ConfigError)

    def git(*args: str, where: Path = file.parent) -> str:
        try:
            done = subprocess.run(
                ["git", *args], cwd=where, capture_output=True, text=True, check=True, timeout=60
            )
        except (OSError, subprocess.SubprocessError) as error:
            detail = getattr(error, "stderr", "") or str(error)
            raise reader.fail("<file>", f"a plan is read from a git repository: {detail.strip()}") from None
        return done.stdout.strip()

    top = Path(git("rev-parse", "--show-toplevel")).resolve()
    name = file.relative_to(top).as_posix()
    if not git("ls-files", "--", name, where=top):
        raise reader.fail("<file>", "not committed: commit the plan, alone, before any of its runs")
    held = subprocess.run(["git", "show", f"HEAD:{name}"], cwd=top, capture_output=True, check=False).stdout
    if hashlib.sha256(held).hexdigest() != registration.sha256:
        raise reader.fail("<file>", "differs from its committed version: the plan runs as it was committed")
    record = {
        "file": name,
        "sha256": registration.sha256,
        "plan_commit": git("log", "-1", "--format=%H", "--", name, where=top),
        "commit": git("rev-parse", "HEAD", where=top),
    }
    return dataclasses.replace(registration, record=record)


ADJUSTMENTS: dict[str, Callable[[list[float]], list[float]]] = {
    "holm": holm,
    "bonferroni": bonferroni,
    "none": list,
}


def confirm(
    registration: Registration, paired: Callable[[Hypothesis], tuple[np.ndarray, np.ndarray]]
) -> dict[str, Any]:
    """Each hypothesis tested as registered on `paired(hypothesis)` (its two things' numbers, paired), its
    p-value adjusted within its family by the plan's rule, and whether the result supports it (adjusted p
    below the plan's alpha)."""
    rules = registration.rules
    tested: dict[str, dict[str, Any]] = {}
    for name, hypothesis in registration.hypotheses.items():
        first, second = paired(hypothesis)
        if len(first) < 2:
            p = math.nan  # nothing to test yet (a user study's first participants)
        elif hypothesis.kind == "equivalent":
            p = tost_p(first, second, hypothesis.margin)
        else:
            p = one_sided(first, second, hypothesis.kind, test=hypothesis.test)
        p = p if math.isfinite(p) else 1.0  # no spread at all, or no pairs: no evidence either way
        tested[name] = {
            "claim": hypothesis.claim,
            "kind": hypothesis.kind,
            "compare": list(hypothesis.compare),
            "under": hypothesis.under,
            "test": hypothesis.test,
            **({"margin": hypothesis.margin} if hypothesis.kind == "equivalent" else {}),
            "seeds": len(first),
            "difference": float((first - second).mean()) if len(first) else math.nan,
            "gain": float(100.0 * (first.mean() - second.mean()) / abs(second.mean()))
            if len(first)
            else math.nan,
            "p": p,
        }
    for family, members in registration.families.items():
        adjusted = ADJUSTMENTS[rules.multiplicity]([tested[m]["p"] for m in members])
        for member, value in zip(members, adjusted, strict=True):
            tested[member].update(family=family, p_adjusted=value, supported=bool(value < rules.alpha))
    return {
        "title": rules.title,
        "registered": rules.registered,
        "alpha": rules.alpha,
        "multiplicity": rules.multiplicity,
        "stopping": rules.stopping,
        "record": registration.record,
        "hypotheses": tested,
    }
