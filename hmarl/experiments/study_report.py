"""A study's report from its results: study.md (the gains, the ratios, every learner, the sweeps, the
factorials, the gains along training) and its figures, study.png, sweep.png and learning.png (docs/study.md).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.experiments.report import component_cells, component_names, gain_text, spread_text
from hmarl.experiments.reproduce import PAPER
from hmarl.experiments.roster import ORACLE, POPULATION
from hmarl.figures import pyplot, save_figure
from hmarl.files import write_json_atomic, write_text_atomic
from hmarl.markdown import table
from hmarl.stats import ci95, holm, paired_difference, resampled_gains

_STYLES = {"tabular_joint": ("tab:red", "x"), "tabular_factored": ("tab:orange", "s"),
           "neural_joint": ("tab:purple", "o"),
           ORACLE[0]: ("black", "_"), POPULATION: ("tab:blue", "D"),
           "neural_population": ("tab:cyan", "D")}  # fmt: skip
"""Each learner's colour and marker in the figures, in the order they are drawn."""
_COLORS = {mark: color for mark, (color, _) in _STYLES.items()}


def write(results: dict[str, Any], out: Path) -> None:
    """study.json, study.md and the figures of `results` (`figures`) into `out`, each written whole or not at
    all."""
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "study.json", results)
    write_text_atomic(out / "study.md", markdown(results))
    drawers = {"study.png": figure, "sweep.png": sweep_figure, "learning.png": learning_figure}
    for name in figures(results):
        drawers[name](results, out / name)


def figures(results: dict[str, Any]) -> list[str]:
    """The figures a study's report draws: study.png where a point is a reading (not a sweep's), sweep.png for
    a sweep, learning.png where gains were measured along training."""
    parts = results["readings"].values()
    drawn = ["study.png"] if any("key" not in part.get("varied", {}) for part in parts) else []
    drawn += ["sweep.png"] if sweeps(results) else []
    drawn += ["learning.png"] if any("trajectory" in part for part in parts) else []
    return drawn


def _quiz(results: dict[str, Any]) -> bool:
    """Whether a study is of the Quiz, whose gains the paper's +27 % and +8 % are a reference for."""
    return bool(results["plan"].get("domain", "quiz") == "quiz")


def markdown(results: dict[str, Any]) -> str:
    study_plan, window, parts = results["plan"], results["window"], results["readings"]
    quiz = _quiz(results)
    population = any("vs_population" in g for part in parts.values() for g in part["gains"].values())
    varied = any("varied" in part for part in parts.values())
    kind = ("point" if varied else "reading") + ("" if len(parts) == 1 else "s")
    oracle = " (and the myopic imitation oracle)" * any(ORACLE[0] in p["learners"] for p in parts.values())
    lines = [
        f"# The study{'' if quiz else ' of ' + study_plan['domain']}: {len(parts)} {kind} x "
        f"{len(study_plan['learners'])} learners{oracle} x {len(study_plan['seeds'])} seeds x "
        f"{study_plan['episodes']} episodes",
        "",
        f"Mean reward over the last {window} episodes, 95 % interval over seeds; imitations per exchange; "
        "gains with 95 % paired-bootstrap intervals over seeds (the same seeds, so the same users, for "
        "every learner), and in brackets the difference in mean reward.",
        "",
        *_confirmation_lines(results),
        "## Gains of learnt coordination",
        "",
    ]
    baselines = ["verbal_only", "handcoded", *(["population"] if population else [])]
    header = ["reading", "learner", "over verbal-only", "over hand-coded"]
    lines += table(
        [*header, *(["over population-fixed"] if population else []), *(["paper"] if quiz else [])],
        (
            [reading, _MARKS.get(learner, learner), *(gain_text(gain.get(f"vs_{b}")) for b in baselines),
             *(["+27 % / +8 %"] if quiz else [])]
            for reading, part in parts.items()
            for learner, gain in part["gains"].items()
        ),
    )  # fmt: skip
    lines += _tests_lines(results)
    implied = results["paper"]["ratio_handcoded_over_verbal_only"]
    lines += [
        "",
        "## Consistency: hand-coded / verbal-only"
        + (f" (the paper's numbers imply {implied:.2f})" if quiz else ""),
        "",
    ]
    lines += table(
        ["reading", "tabular", "neural"],
        (
            [reading, *(_ratio(part, kind) for kind in ("tabular", "neural"))]
            for reading, part in parts.items()
        ),
    )
    lines += ["", "(95 % paired-bootstrap intervals over seeds.)"]
    lines += _sweep_lines(results)
    lines += _factorial_lines(results)
    lines += _trajectory_lines(results)
    names = component_names(next(iter(results["readings"].values()))["learners"])
    header = ["reading", "learner", "mean reward", "95 % CI", "imitations per exchange", *names]
    rows = [
        [
            reading, _MARKS.get(learner, learner), f"{row['mean']:.2f}", spread_text(row["ci95"]),
            f"{row['imitation_rate']:.3f}", *component_cells(row["components"], names, shares=False),
        ]
        for reading, part in results["readings"].items()
        for learner, row in part["learners"].items()
    ]  # fmt: skip
    lines += ["", "## Every learner", "", *table(header, rows)]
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
    lines += _methods_lines(results)
    return "\n".join(lines) + "\n"


_CONFIRMATION_HEADER = ["hypothesis", "claim", "test", "seeds", "difference in reward", "gain", "p",
                        "adjusted p (family)", "supported"]  # fmt: skip


def _confirmation_lines(results: dict[str, Any]) -> list[str]:
    """study.md's first part for a pre-registered study: the plan's record and each hypothesis's test."""
    found = results.get("confirmation")
    if found is None:
        return []
    record = found["record"]
    rows = [
        [
            name,
            tested["claim"],
            f"{tested['kind']}, {tested['test']}"
            + (f", margin ±{tested['margin']:g} %" if "margin" in tested else ""),
            str(tested["seeds"]),
            f"{tested['difference']:+.2f}",
            f"{tested['gain']:+.1f} %",
            f"{tested['p']:.3g}",
            f"{tested['p_adjusted']:.3g} ({tested['family']})",
            "yes" if tested["supported"] else "no",
        ]
        for name, tested in found["hypotheses"].items()
    ]
    return [
        f"## Confirmation: {found['title']}",
        "",
        f"Pre-registered in `{record['file']}` (sha256 {record['sha256']}), committed in "
        f"{record['plan_commit']} on {found['registered']}; run from commit {record['commit']}. Level "
        f"{found['alpha']:g}, {found['multiplicity']} within each family; stopping rule: "
        f"{found['stopping']}.",
        "",
        *table(_CONFIRMATION_HEADER, rows),
        "",
    ]


def _tests_lines(results: dict[str, Any]) -> list[str]:
    """study.md's table of every comparison's tests: the difference in reward, the gain's two intervals, d_z,
    the two p-values, the seeds won, the Holm-adjusted p within its family and what it supports."""
    rows = [
        [
            reading,
            f"{_MARKS.get(learner, learner)} vs {key.removeprefix('vs_').replace('_', '-')}",
            _interval_text(found.get("difference"), found.get("difference_interval"), ""),
            _interval_text(found["value"], found["interval"], " %"),
            _interval_text(None, found.get("t_interval"), " %"),
            _number(found.get("d_z"), ".2f"),
            _number(found.get("p_t"), ".3g"),
            _number(found.get("p_wilcoxon"), ".3g"),
            f"{found['wins']} of {found['seeds']}" if "wins" in found else "",
            _number(found.get("p_holm"), ".3g") + f" ({found['family']})" * ("family" in found),
            found.get("verdict", "")
            + " (the intervals disagree)" * bool(found.get("disagree"))
            + (f" (the runs of {found['same_as'].replace('_', '-')})" if "same_as" in found else ""),
        ]
        for reading, part in results["readings"].items()
        for learner, gains in part["gains"].items()
        for key, found in gains.items()
    ]
    if not any(row[-1] for row in rows):
        return []
    header = ["reading", "comparison", "difference in reward (95 % t)", "gain (95 % bootstrap)",
              "gain (95 % t, delta method)", "d_z", "p (t)", "p (Wilcoxon)", "seeds won", "Holm p (family)",
              "supports"]  # fmt: skip
    return [
        "",
        "## Tests of the comparisons",
        "",
        "Each comparison paired by seed. `higher` or `lower`: the Holm-adjusted p of the paired t-test is "
        f"below {results['statistics']['alpha']:g} within its family; `equivalent`: the gain's 90 % interval "
        "lies inside the margin (TOST); else `not distinguished` at this number of seeds.",
        "",
        *table(header, rows),
    ]


def _interval_text(value: float | None, interval: Sequence[float] | None, unit: str) -> str:
    """`+1.75 (-0.16 to +3.67)`, the value or the interval alone, or nothing."""
    shown = "" if value is None else f"{value:+.2f}{unit}"
    if interval is not None:
        shown += (
            f" ({interval[0]:+.2f} to {interval[1]:+.2f})"
            if shown
            else f"{interval[0]:+.2f} to {interval[1]:+.2f}{unit}"
        )
    return shown


def _number(value: float | None, spec: str) -> str:
    return "" if value is None else format(value, spec)


def _methods_lines(results: dict[str, Any]) -> list[str]:
    """study.md's footer: how each figure was computed, the families and the margin (study.json's
    `statistics`)."""
    found = results.get("statistics")
    if found is None:
        return []
    return [
        "",
        "## Methods",
        "",
        *(f"- {name}: {text}." for name, text in found["methods"].items()),
        "- families (Holm within each, per reading or per sweep or grid): "
        + "; ".join(f"{name}, {text}" for name, text in found["families"].items())
        + ".",
    ]


def _ratio(part: dict[str, Any], kind: str) -> str:
    """A reading's hand-coded / verbal-only of one kind of learner, with its interval where it has one."""
    ratio = part["ratio_handcoded_over_verbal_only"]
    if kind not in ratio:
        return ""
    interval = part.get("ratio_interval", {}).get(kind, {}).get("interval")
    return f"{ratio[kind]:.2f}" + (f" ({interval[0]:.2f} to {interval[1]:.2f})" if interval else "")


def sweeps(results: dict[str, Any]) -> dict[tuple[str, str], list[tuple[str, Any]]]:
    """The varied points of a study, by reading and key: each point's name and value, in the order of the
    values where every value lies on an axis (`abscissa`; a list need not be given in order), else as given.
    """
    found: dict[tuple[str, str], list[tuple[str, Any]]] = {}
    for name, part in results["readings"].items():
        varied = part.get("varied")
        if varied is not None and "key" in varied:
            found.setdefault((varied["reading"], varied["key"]), []).append((name, varied["value"]))
    for named in found.values():
        if all(abscissa(value) is not None for _, value in named):
            named.sort(key=lambda point: abscissa(point[1]) or 0.0)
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
        marks = _marks([results["readings"][n]["gains"] for n, _ in found])
        lines += ["", f"## {reading}, {key} varied: gain over hand-coded", ""]
        lines += table(
            [key, *(_MARKS.get(m, m) for m in marks)],
            (
                [json.dumps(value), *_over_handcoded(results["readings"][name]["gains"], marks)]
                for name, value in found
            ),
        )
        where = []
        for mark in marks:
            points_ = [(abscissa(v), _over(results, n, mark)) for n, v in found]
            shown = [(x, g["value"]) for x, g in points_ if x is not None and g is not None]
            if len(shown) < 2:
                continue
            shown.sort()
            at = crossings([x for x, _ in shown], [y for _, y in shown])
            some = "" if len(shown) == len(points_) else f" (on its {len(shown)} points)"
            measured = sorted((abscissa(v), n) for n, v in found if _over(results, n, mark) is not None)
            where.append(
                f"{_MARKS.get(mark, mark)}{some}: "
                + (", ".join(f"{x:.2f}" for x in at) if at else "does not cross zero in this range")
                + (_crossing_interval(results, measured, mark) if at else "")
            )
        if where:
            lines += [
                "",
                "Where the mean gain crosses zero (linear between the points; for the first crossing, its "
                "95 % interval from the seeds' bootstrap, resampled together over the points, and how often "
                "a resample does not cross): " + "; ".join(where) + ".",
            ]
    return lines


def _crossing_interval(results: dict[str, Any], measured: Sequence[tuple[Any, str]], mark: str) -> str:
    """` (0.37 to 0.68; 2 % no crossing)`: the first crossing of zero by `mark`'s gain over its hand-coded
    learner, on the bootstrap's resamples of the seeds (`hmarl.stats.resampled_gains`, the same for every
    point), its percentile interval and the share of resamples that do not cross."""
    baseline = "neural_handcoded" if mark.startswith("neural") else "tabular_handcoded"
    learners = [results["readings"][name]["learners"] for _, name in measured]
    gains = np.array(
        [resampled_gains(np.array(at[mark]["seeds"]), np.array(at[baseline]["seeds"])) for at in learners]
    )
    xs = [float(x) for x, _ in measured]
    first = [found[0] for found in (crossings(xs, list(column)) for column in gains.T) if found]
    if not first:
        return " (no resample crosses)"
    low, high = np.percentile(first, [2.5, 97.5])
    return f" ({low:.2f} to {high:.2f}; {100 * (1 - len(first) / gains.shape[1]):.0f} % no crossing)"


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
        marks = _marks(list(gains_of.values()))
        lines += ["", f"## {reading}, a factorial of {' x '.join(keys)}: gain over hand-coded", ""]
        lines += table(
            [*keys, *(_MARKS.get(m, m) for m in marks)],
            (
                [*(json.dumps(settings[key]) for key in keys), *_over_handcoded(gains_of[name], marks)]
                for name, settings in cells
            ),
        )
        lines += [
            "",
            "Main effects (the mean gain over the cells at each value, the other factors averaged over; in "
            "brackets the mean difference in reward, in points):",
        ]
        for mark in marks:
            found = [
                (settings, gains_of[name][mark]["vs_handcoded"])
                for name, settings in cells
                if "vs_handcoded" in gains_of[name].get(mark, {})
            ]
            if len(found) < len(cells):
                continue
            effects = main_effects([(settings, gain["value"]) for settings, gain in found])
            points = main_effects([(settings, gain.get("difference", math.nan)) for settings, gain in found])
            said = "; ".join(
                f"{key.rsplit('.', 1)[-1]} "
                + " -> ".join(
                    f"{json.dumps(v)} {m:+.1f} %" + ("" if math.isnan(d) else f" [{d:+.2f}]")
                    for (v, m), (_, d) in zip(levels, points[key], strict=True)
                )
                for key, levels in effects.items()
            )
            lines.append(f"- {_MARKS.get(mark, mark)}: {said}.")
        tested = [(mark, factor_effects(results, cells, mark)) for mark in marks]
        lines += [
            "",
            "Main effects tested seed by seed (at each value, the mean over its cells of each seed's "
            "difference in reward over hand-coded; the second value's minus the first's, in points, with its "
            "95 % t interval; paired t-test, Holm over the learner's factors):",
        ]
        lines += [
            f"- {_MARKS.get(mark, mark)}: "
            + "; ".join(
                f"{key.rsplit('.', 1)[-1]} {json.dumps(e['from'])} -> {json.dumps(e['to'])} "
                f"{e['difference']:+.2f} ({e['difference_interval'][0]:+.2f} to "
                f"{e['difference_interval'][1]:+.2f}, Holm p {e['p_holm']:.2g})"
                for key, e in effects.items()
            )
            + "."
            for mark, effects in tested
            if effects and all("p_holm" in e for e in effects.values())
        ]
    return lines


def factor_effects(
    results: dict[str, Any], cells: Sequence[tuple[str, dict[str, Any]]], mark: str
) -> dict[str, dict[str, Any]]:
    """Each two-valued factor's main effect on `mark`'s reward difference over the hand-coded learner of its
    kind, seed by seed: at each value the mean over its cells of each seed's difference, the second value's
    against the first's (`hmarl.stats.paired_difference`), with Holm's adjustment over the factors (`p_holm`,
    where every factor has a p). The seeds are the blocks: every cell ran the same seeds."""
    baseline = "neural_handcoded" if mark.startswith("neural") else "tabular_handcoded"
    differences = {}
    for name, _ in cells:
        learners = results["readings"][name]["learners"]
        if mark not in learners or baseline not in learners:
            return {}
        differences[name] = np.array(learners[mark]["seeds"]) - np.array(learners[baseline]["seeds"])
    effects: dict[str, dict[str, Any]] = {}
    for key in cells[0][1]:
        values = list(dict.fromkeys(json.dumps(settings[key]) for _, settings in cells))
        if len(values) != 2:
            continue
        at = [
            np.mean([differences[name] for name, settings in cells if json.dumps(settings[key]) == v], axis=0)
            for v in values
        ]
        effects[key] = {
            "from": json.loads(values[0]),
            "to": json.loads(values[1]),
            **paired_difference(at[1], at[0]),
        }
    p_values = [effect["p_t"] for effect in effects.values() if effect.get("p_t") is not None]
    if effects and len(p_values) == len(effects):
        for effect, adjusted in zip(effects.values(), holm(p_values), strict=True):
            effect["p_holm"] = adjusted
    return effects


def _trajectory_lines(results: dict[str, Any]) -> list[str]:
    """study.md's part on the gains along training: each over hand-coded at the first, middle and last
    point."""
    tracks = [
        (name, part["trajectory"]) for name, part in results["readings"].items() if "trajectory" in part
    ]
    if not tracks or len(tracks[0][1]["episodes"]) < 3:
        return []
    ends = tracks[0][1]["episodes"]
    picks = [0, len(ends) // 2, len(ends) - 1]
    window = results["window"]
    rows = (
        [name, _MARKS.get(mark, mark),
         *(gain_text({"value": gain["value"][i], "interval": gain["interval"][i]}) for i in picks)]
        for name, track in tracks
        for mark, gain in track["gain_vs_handcoded"].items()
    )  # fmt: skip
    lines = [
        "",
        f"## Along training: gain over hand-coded over the {window} episodes before (learning.png)",
        "",
        *table(["reading", "learner", *(f"episode {ends[i]}" for i in picks)], rows),
    ]
    slopes = [
        f"{name}, {_MARKS.get(mark, mark)}: {found['value']:+.1f} ({found['interval'][0]:+.1f} to "
        f"{found['interval'][1]:+.1f}) from episode {found['from']}"
        for name, track in tracks
        for mark, gain in track["gain_vs_handcoded"].items()
        if (found := gain.get("slope")) is not None
    ]
    if slopes:
        lines += [
            "",
            "Does the gain still move where training ends? Its slope in percentage points per tenfold "
            "episodes over the last tenfold of training (least squares on log10 of the episode; 95 % "
            "interval from the seeds' bootstrap): " + "; ".join(slopes) + ".",
        ]
    return lines


def _marks(gains: Sequence[dict[str, Any]]) -> list[str]:
    """The learners measured against hand-coded gestures that some of `gains` has, in the report's order."""
    return [m for m in _STYLES if any(m in g for g in gains)]


def _over_handcoded(gains: dict[str, Any], marks: Sequence[str]) -> list[str]:
    """Each of `marks`' gain over hand-coded gestures in a point's `gains`, as the tables write it."""
    return [gain_text(gains.get(m, {}).get("vs_handcoded")) for m in marks]


_MARKS = {ORACLE[0]: "myopic imitation oracle", POPULATION: "population-fixed gestures",
          "neural_population": "population-fixed gestures (network)"}  # fmt: skip
"""How the report names a learner where its key does not say what it is (the oracle bounds imitation, not
reward: docs/study.md)."""


def _over(results: dict[str, Any], point: str, mark: str) -> dict[str, Any] | None:
    """A learner's gain over hand-coded gestures at a point of a study (None where it has none)."""
    found: dict[str, Any] | None = results["readings"][point]["gains"].get(mark, {}).get("vs_handcoded")
    return found


def _named(mark: str) -> str:
    """A learner as a figure's legend names it."""
    return _MARKS.get(mark, mark.replace("_", " "))


def _shown(value: Any) -> str:
    """A setting's value as an axis shows it: a file by its stem, other text as it is, the rest as JSON."""
    if isinstance(value, str):
        return Path(value).stem if "/" in value else value
    return json.dumps(value)


def _tick(name: str, part: dict[str, Any], *, keyed: bool = False) -> str:
    """A point's label on an axis: a reading's name, or a grid cell's values one to a line; `keyed`: each
    value after its key's last part (cells of grids over different settings side by side)."""
    settings = part.get("varied", {}).get("settings")
    if not settings:
        return name
    return "\n".join(
        f"{key.rsplit('.', 1)[-1]} {_shown(value)}" if keyed else _shown(value)
        for key, value in settings.items()
    )


def figure(results: dict[str, Any], path: Path, *, title: str | None = None) -> None:
    """`study.png`: per reading, each joint learner's gain over hand-coded gestures with its interval, and the
    oracle's; `title` replaces the one the plan gives."""
    plt = pyplot()
    readings = list(results["readings"])
    figure_, axes = plt.subplots(figsize=(max(6.0, 1.6 * len(readings) + 2), 4.5), dpi=120)
    shown = [m for m in _STYLES if any(m in results["readings"][r]["gains"] for r in readings)]
    for number, mark in enumerate(shown):
        offset = (number - (len(shown) - 1) / 2) * 0.15
        xs, ys, low, high = [], [], [], []
        for x, reading in enumerate(readings):
            gain = _over(results, reading, mark)
            if gain is None:
                continue
            xs.append(x + offset)
            ys.append(gain["value"])
            interval = gain["interval"] or [gain["value"], gain["value"]]
            low.append(gain["value"] - interval[0])
            high.append(interval[1] - gain["value"])
        color, marker = _STYLES[mark]
        label = _named(mark)
        axes.errorbar(xs, ys, yerr=[low, high], fmt=marker, color=color, capsize=3, label=label, markersize=7)
    if _quiz(results):
        axes.axhline(
            PAPER["gain_vs_handcoded"], color="tab:green", linestyle="--", linewidth=1, label="paper: +8 %"
        )
    axes.axhline(0.0, color="grey", linewidth=0.8)
    parts = [results["readings"][reading] for reading in readings]
    cells = [part["varied"]["settings"] for part in parts if "settings" in part.get("varied", {})]
    grid = len(cells) == len(parts)
    one = grid and all(list(cell) == list(cells[0]) for cell in cells)  # one grid: the settings named once
    ticks = [_tick(name, part, keyed=grid and not one) for name, part in zip(readings, parts, strict=True)]
    axes.set_xticks(range(len(readings)), ticks, fontsize=7 if grid else None)
    if one:
        axes.set_xlabel(" / ".join(cells[0]), fontsize=8)
    axes.set_ylabel("gain over hand-coded gestures (%)")
    seeds, episodes = len(results["plan"]["seeds"]), results["plan"]["episodes"]
    axes.set_title(
        title
        or f"Learnt coordination against hand-coded gestures, per {'cell' if grid else 'reading'} ({seeds} "
        f"seeds x {episodes} episodes)"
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
    figure_, axes = plt.subplots(1, len(found), figsize=(5.0 * len(found), 4.0), dpi=120, squeeze=False)
    for axis, ((reading, key), named) in zip(axes[0], found.items(), strict=True):
        numeric = all(abscissa(value) is not None for _, value in named)
        for mark, color in _COLORS.items():
            shown = []
            for index, (name, value) in enumerate(named):
                gain = _over(results, name, mark)
                if gain is not None:
                    x = abscissa(value) if numeric else float(index)
                    interval = gain["interval"] or [gain["value"], gain["value"]]
                    shown.append((x, gain["value"], interval[0], interval[1]))
            if not shown:
                continue
            shown.sort()
            xs, ys, low, high = (list(column) for column in zip(*shown, strict=True))
            axis.plot(xs, ys, marker="o", color=color, label=_named(mark))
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
    episodes before each point, with its 95 % band: whether a gap closes with more episodes or stays. A study
    of one reading (a learning budget) also draws each learner's mean reward along training, with its 95 %
    t-band over seeds, beside it."""
    plt = pyplot()
    parts = [(name, part["trajectory"]) for name, part in results["readings"].items() if "trajectory" in part]
    if len(results["readings"]) == 1 and len(parts) == 1 and parts[0][1]["gain_vs_handcoded"]:
        parts.append((f"{parts[0][0]}: mean reward", {**parts[0][1], "gain_vs_handcoded": {}}))
    columns = min(3, len(parts))
    rows = -(-len(parts) // columns)
    figure_, axes = plt.subplots(rows, columns, figsize=(4.6 * columns, 3.4 * rows), dpi=110, squeeze=False)
    for axis, (name, track) in zip(axes.flat, parts, strict=False):
        for mark, gain in track["gain_vs_handcoded"].items():
            low = [v if i is None else i[0] for v, i in zip(gain["value"], gain["interval"], strict=True)]
            high = [v if i is None else i[1] for v, i in zip(gain["value"], gain["interval"], strict=True)]
            color = _COLORS.get(mark, "grey")
            axis.plot(track["episodes"], gain["value"], color=color, label=_named(mark))
            axis.fill_between(track["episodes"], low, high, color=color, alpha=0.15)
        if track["gain_vs_handcoded"]:
            axis.axhline(0.0, color="grey", linewidth=0.8)
            axis.set_ylabel("gain over hand-coded (%)", fontsize=8)
        else:  # the learners' rewards (no hand-coded learner to measure against, or beside the gains)
            spare = iter(("tab:green", "tab:brown", "tab:olive", "tab:cyan", "tab:pink", "grey"))
            for mark, means in track["mean_reward"].items():
                color = _COLORS.get(mark) or next(spare, "grey")
                axis.plot(track["episodes"], means, color=color, label=_named(mark))
                if "seeds" in track:  # a trajectory without per-seed values has no band
                    bands = [ci95(row) or 0.0 for row in track["seeds"][mark]]
                    axis.fill_between(
                        track["episodes"],
                        np.subtract(means, bands),
                        np.add(means, bands),
                        color=color,
                        alpha=0.15,
                    )
            axis.set_ylabel("mean reward", fontsize=8)
            axis.legend(fontsize=7, loc="best")
        axis.set_title(name, fontsize=9)
        axis.set_xlabel("episodes", fontsize=8)
        axis.grid(alpha=0.3)
    for axis in list(axes.flat)[len(parts) :]:
        axis.set_visible(False)
    axes.flat[0].legend(fontsize=7, loc="best")
    window = results["window"]
    figure_.suptitle(f"Gains along training, each over the {window} episodes before (95 % bands)", fontsize=9)
    figure_.tight_layout()
    save_figure(figure_, path)
