"""A study's numbers once its runs are summarised: the comparisons between its learners, how they went along
training, and the merge of finished studies into one (docs/study.md).

Every comparison is computed from the learners' per-seed means (`hmarl.stats.compare`), so a merge of
studies that ran different learners under one reading computes what the one study of them all would. The
comparisons fall into families (`FAMILIES`), within which their p-values are adjusted by Holm's method
(`adjust`): per reading, or per sweep or grid for its points.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.errors import ConfigError
from hmarl.experiments.roster import JOINT, LEARNERS, OLD_NAMES, ORACLE, POPULATIONS
from hmarl.experiments.summary import Curves
from hmarl.sim.readings import READINGS
from hmarl.stats import (
    ALPHA,
    METHODS,
    RESAMPLES,
    compare,
    gain,
    holm,
    paired_gain,
    paired_ratio,
    resampled_gains,
)

TRAJECTORY_POINTS = 20
"""Where along training a study measures its comparisons again (`trajectory`)."""

FAMILIES = {
    "baselines": "each joint learner against each baseline of its kind",
    "oracle": "the oracle and the population-fixed gestures against hand-coded gestures",
    "factored": "the joint table against the factored one",
}
"""The kinds of comparison whose p-values are adjusted together, per reading (or per sweep or grid)."""


_FIXED = [
    (ORACLE[0], "tabular_handcoded"),
    *((fixed, f"{kind}_handcoded") for fixed, kind in POPULATIONS.items()),
]
"""The learners with fixed or oracle gestures measured against hand-coded gestures, each with the hand-coded
learner of its kind."""


def _against_handcoded() -> list[tuple[str, str]]:
    """Each learner measured against hand-coded gestures, and the hand-coded learner of its kind."""
    return [*((joint, f"{kind}_handcoded") for joint, kind in JOINT.items()), *_FIXED]


def trajectory(curves: dict[str, Curves], episodes: int, window: int, bootstrap: int) -> dict[str, Any]:
    """How the comparisons went over training (is a gap slow learning, or where it ends?): at 20 evenly spaced
    episodes, the last the runs' end, each seed's mean reward over the `window` episodes before it, and from
    those (`along`) each learner's mean over seeds and each gain over hand-coded with its interval."""
    ends = sorted({int(end) for end in np.rint(np.linspace(window, episodes, TRAJECTORY_POINTS))})
    seeds = {
        name: [[float(c["reward"][end - window : end].mean()) for c in runs] for end in ends]
        for name, runs in curves.items()
    }
    return along({"episodes": ends, "seeds": seeds}, bootstrap)


def along(track: dict[str, Any], bootstrap: int = RESAMPLES) -> dict[str, Any]:
    """A trajectory's means and gains from its per-seed means (`seeds`: by learner, one row per point, one
    value per seed): each learner's mean over seeds, and each joint learner's, the oracle's and the
    population-fixed gestures' gain over hand-coded of their kind with 95 % paired-bootstrap intervals (at the
    end, the study's own gains)."""
    per_seed = {name: np.array(rows) for name, rows in track["seeds"].items()}
    gains: dict[str, Any] = {}
    for mark, baseline in _against_handcoded():
        if mark in per_seed and baseline in per_seed:
            found = [
                paired_gain(per_seed[mark][i], per_seed[baseline][i], bootstrap)
                for i in range(len(track["episodes"]))
            ]
            gains[mark] = {"value": [g["value"] for g in found], "interval": [g["interval"] for g in found]}
            slope = decade_slope(track["episodes"], per_seed[mark], per_seed[baseline], bootstrap)
            if slope is not None:
                gains[mark]["slope"] = slope
    return {
        "episodes": track["episodes"],
        "seeds": track["seeds"],
        "mean_reward": {name: [float(v) for v in means.mean(axis=1)] for name, means in per_seed.items()},
        "gain_vs_handcoded": gains,
    }


def decade_slope(
    episodes: Sequence[int], learner: np.ndarray, baseline: np.ndarray, bootstrap: int = RESAMPLES
) -> dict[str, Any] | None:
    """Whether a gain still moves where training ends: the least-squares slope of the gain over hand-coded
    (percentage points) against log10 of the episode, over the points of the last tenfold of training (from a
    tenth of the episodes on), with its 95 % interval on the bootstrap's resamples of the seeds (the same at
    every point; `undefined` counts the resamples left out, whose baseline's mean is 0 at a point); None with
    fewer than three such points. `learner` and `baseline`: one row of per-seed means per point."""
    kept = [i for i, end in enumerate(episodes) if end >= episodes[-1] / 10]
    if len(kept) < 3 or learner.shape[1] < 2:
        return None
    design = np.vstack([np.log10([episodes[i] for i in kept]), np.ones(len(kept))]).T
    means = [gain(learner[i].mean(), baseline[i].mean()) for i in kept]
    with np.errstate(divide="ignore", invalid="ignore"):
        resampled = np.array([resampled_gains(learner[i], baseline[i], bootstrap) for i in kept])
    defined = np.isfinite(resampled).all(axis=0)  # a resample whose baseline's mean is 0 has no gain
    slopes = np.linalg.lstsq(design, resampled[:, defined], rcond=None)[0][0]
    low, high = np.percentile(slopes, [2.5, 97.5])
    value = float(np.linalg.lstsq(design, np.array(means), rcond=None)[0][0])
    found = {"value": value, "interval": [float(low), float(high)], "from": int(episodes[kept[0]])}
    return found if defined.all() else {**found, "undefined": int((~defined).sum())}


def compared(learners: dict[str, Any], bootstrap: int = RESAMPLES) -> dict[str, Any]:
    """A reading's comparisons from its learners' per-seed means (`learner_summary`'s `seeds`, the same
    numbers the runs give, so a merge of parts computes what one study would): each joint learner against the
    baselines of its kind, the oracle and the population-fixed gestures against hand-coded gestures, the joint
    table against the factored one (`hmarl.stats.compare`, each with its family), the ratio hand-coded /
    verbal-only and its interval. The families' adjusted p-values are `adjust`'s, over the whole study."""
    finals = {name: np.array(row["seeds"]) for name, row in learners.items()}
    gains: dict[str, Any] = {}
    against: dict[str, dict[str, str]] = {}  # per learner, the baseline of each of its comparisons

    def measure(mark: str, key: str, other: str, family: str) -> None:
        if mark not in finals or other not in finals:
            return
        done = against.setdefault(mark, {})
        twins = [k for k, b in done.items() if np.array_equal(finals[b], finals[other])]
        if twins:  # the same numbers as a baseline compared already (the file is the best fixed one)
            gains[mark][key] = {**gains[mark][twins[0]], "same_as": twins[0]}
        else:
            found = compare(finals[mark], finals[other], bootstrap)
            gains.setdefault(mark, {})[key] = {**found, "family": family}
        done[key] = other

    for joint, kind in JOINT.items():
        for baseline in ("verbal_only", "handcoded", "population"):
            measure(joint, f"vs_{baseline}", f"{kind}_{baseline}", "baselines")
    for other, baseline in _FIXED:
        measure(other, "vs_handcoded", baseline, "oracle")
    measure("tabular_joint", "vs_factored", "tabular_factored", "factored")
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


def adjust(readings: dict[str, Any]) -> None:
    """Holm's adjustment of the paired t-tests' p-values within each family, written into each comparison
    (`p_holm`, and `family` named in full: the reading, or its sweep's or grid's points together, and the kind
    of comparison) with its `verdict`. A comparison with the same numbers as another of its learner's
    (`same_as`: the population-fixed gestures where they are the file's) is one test, counted once."""
    families: dict[str, list[dict[str, Any]]] = {}
    for name, part in readings.items():
        group = "~".join(re.sub(r"\d+$", "", piece) for piece in name.split("~"))
        for gains in part["gains"].values():
            for found in gains.values():
                found["family"] = f"{group}: {found['family'].rpartition(': ')[2]}"
                families.setdefault(found["family"], []).append(found)
    for members in families.values():
        tested = [found for found in members if found.get("p_t") is not None and "same_as" not in found]
        for found, adjusted in zip(tested, holm([found["p_t"] for found in tested]), strict=True):
            found["p_holm"] = adjusted
    for part in readings.values():
        for gains in part["gains"].values():
            for found in gains.values():
                if "same_as" in found:
                    found["p_holm"] = gains[found["same_as"]].get("p_holm")
                found["verdict"] = verdict(found)


def verdict(found: dict[str, Any]) -> str:
    """What a comparison supports: `higher` or `lower` where its Holm-adjusted p is below `ALPHA`,
    `equivalent` where its TOST shows the gain within the margin, else `not distinguished` (at this n)."""
    if found.get("p_holm") is not None and found["p_holm"] < ALPHA:
        return "higher" if found["difference"] > 0 else "lower"
    if found.get("tost", {}).get("equivalent"):
        return "equivalent"
    return "not distinguished"


def statistics() -> dict[str, Any]:
    """What study.json says of its methods: each figure's, the level, the margin and the families."""
    return {"alpha": ALPHA, "resamples": RESAMPLES, "methods": METHODS, "families": FAMILIES}


def ratio_intervals(learners: dict[str, Any], bootstrap: int = RESAMPLES) -> dict[str, Any]:
    """Per kind, hand-coded / verbal-only with its 95 % paired-bootstrap interval, from the learners' per-seed
    means (a merged study's intervals come from its own numbers, whether its file holds them or not)."""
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
    results = renamed(results)
    for key, kind in (("plan", dict), ("readings", dict), ("window", int)):
        if not isinstance(results.get(key), kind):
            raise ConfigError(str(file), key, f"missing or not a {kind.__name__}: not a study's results")
    for key in ("seeds", "episodes", "learners"):
        if key not in results["plan"]:
            raise ConfigError(str(file), f"plan.{key}", "missing: not a study's results")
    return file, results


def renamed(data: Any) -> Any:
    """A study's results with every learner's key as it is named now (`OLD_NAMES`: the oracle's was
    `ceiling`), wherever a learner's key stands in them; every value as it was."""
    if isinstance(data, dict):
        return {OLD_NAMES.get(key, key): renamed(value) for key, value in data.items()}
    if isinstance(data, list):
        return [renamed(value) for value in data]
    return data


def _joined(earlier: tuple[Path, Any], later: tuple[Path, Any]) -> Any:
    """One reading of two studies that ran different learners under it (the same reading, the same seeds):
    their learners together, and every comparison computed anew from the per-seed means, as one study would. A
    learner both ran (the oracle, which runs with every study) must have the same numbers in both."""
    (first_file, first), (file, part) = earlier, later
    for key in ("text", "settings", "varied"):
        if first.get(key) != part.get(key):
            raise ConfigError(
                str(file),
                f"readings.{key}",
                f"{part.get(key)!r} differs from {first.get(key)!r} in {first_file}: not the same reading",
            )
    for name in sorted(set(first["learners"]) & set(part["learners"])):  # the oracle runs with every study
        if name != ORACLE[0]:
            raise ConfigError(
                str(file),
                "readings",
                f"{name} under {part['text']!r} also ran in {first_file}: merge each learner's runs once",
            )
        if first["learners"][name] != part["learners"][name]:
            raise ConfigError(str(file), f"readings.learners.{name}", f"differs from its runs in "
                                                                      f"{first_file}: "
                              "a learner run twice must give the same numbers (the same seeds)")  # fmt: skip
    every = [*LEARNERS, ORACLE[0]]
    learners = {**first["learners"], **part["learners"]}
    learners = {
        name: learners[name]
        for name in sorted(learners, key=lambda n: every.index(n) if n in every else len(every))
    }
    joined = {key: value for key, value in first.items() if key in ("text", "settings", "varied")}
    skipped = {  # an earlier study's learner not run there, run by another part
        name: why
        for name, why in {**first.get("skipped", {}), **part.get("skipped", {})}.items()
        if name not in learners
    }
    tracks = [found.get("trajectory") for found in (first, part)]
    track = {}
    if all(t is not None and "seeds" in t for t in tracks) and tracks[0]["episodes"] == tracks[1]["episodes"]:
        rows = {**tracks[0]["seeds"], **tracks[1]["seeds"]}
        track = {
            "trajectory": along({"episodes": tracks[0]["episodes"], "seeds": {n: rows[n] for n in learners}})
        }
    return {
        **joined,
        "learners": learners,
        **compared(learners),
        **track,
        **({"skipped": skipped} if skipped else {}),
    }


def merge(sources: Sequence[Path]) -> dict[str, Any]:
    """One study's results from finished studies (each a study directory or its study.json), every reading
    from one of them, or from several that ran different learners under it (`_joined`): the results a study of
    all their readings and learners gives (each reading's numbers depend only on its own runs), except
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
            else:  # its comparisons as this version computes them, from its per-seed means
                part = {**part, **compared(part["learners"])}
                if "seeds" in part.get("trajectory", {}):
                    part["trajectory"] = along(part["trajectory"])
            readings[reading] = (file, part)
    known = list(READINGS)
    order = sorted(readings, key=lambda name: known.index(name) if name in known else len(known))
    learners = {name for _, results in found for name in results["plan"]["learners"]}
    every = list(LEARNERS)
    merged = {reading: readings[reading][1] for reading in order}
    adjust(merged)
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
        "readings": merged,
        "statistics": statistics(),
        **({"skipped": first["skipped"]} if "skipped" in first else {}),
        "wall_seconds": sum(float(results.get("wall_seconds", 0.0)) for _, results in found),
        "merged": [
            {"readings": list(results["readings"]), "wall_seconds": results.get("wall_seconds")}
            for _, results in found
        ],
    }
