"""A user study's results (`hmarl results STUDY.yaml`): the data exported and a report per condition.

Written into the output directory, each file whole or not at all:
- `records.jsonl` (every record of `hmarl.serve.export`), `games.csv`, `exchanges.csv` and `answers.csv`:
  pseudonymous, withdrawn participants absent;
- `report.md` and `report.json`: per condition, the ratings of each item (mean and 95 % t-interval over
  participants) and the in-game measures (reward, imitations per dialogue, exchanges per dialogue); per pair
  of conditions a paired test of each item over the participants who rated both (Wilcoxon's signed-rank test,
  and the mean difference with its 95 % t-interval), and, where every participant rated every condition,
  Friedman's test over all of them; scipy's implementations;
- `ratings.png`: each item's mean rating per condition with its interval.

Practice games are left out of every analysis, and so is every participant who failed an attention check or
did not finish (their data stay in the exports); the report counts them.

With a pre-registration (`plan`, the one plan schema of `hmarl.registration`; its `run` names the planned
number of participants and the scales, each the mean of its items), the report puts the registered primary
tests first: per hypothesis the participants paired, the mean difference of the scale score, Cohen's d_z, the
matched-pairs rank-biserial r, the one-sided p and its Holm-adjusted p within its family; then each scale's
Cronbach's alpha per condition, the order of games (the Latin square's positions) and the carry-over (each
condition after each other), and everything else marked exploratory. Below the planned number it warns. No
interval leaves the scale: a mean's is clipped to 1..points, a difference's to +-(points - 1).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.figures import pyplot, save_figure
from hmarl.files import write_json_atomic, write_text_atomic
from hmarl.markdown import table
from hmarl.registration import Registration, confirm
from hmarl.serve.export import records
from hmarl.serve.store import Store
from hmarl.serve.studyfile import StudyFile
from hmarl.stats import ci95, cohens_dz, cronbach_alpha, paired_n, rank_biserial

MEASURES = ("reward", "imitations", "turns")


def analyse(
    study: StudyFile, rows: Sequence[dict[str, Any]], plan: Registration | None = None
) -> dict[str, Any]:
    """The report's numbers from the export's records (see the module docstring)."""
    from scipy import stats

    questionnaire = study.questionnaire
    items = [i.name for i in questionnaire.items]
    checks = {i.name: i.expect for i in questionnaire.attention}
    games = [r for r in rows if r["kind"] == "game" and not r["practice"]]
    answers = [r for r in rows if r["kind"] == "answer" and not r["practice"]]
    people = sorted({r["number"] for r in rows if r["kind"] == "game"})
    failed = sorted({a["number"] for a in answers if a["item"] in checks and a["value"] != checks[a["item"]]})
    unfinished = sorted(
        {g["number"] for g in games if g["ended"] is None}
        | {
            g["number"]
            for g in games
            if not any(a["number"] == g["number"] and a["game"] == g["game"] for a in answers)
        }
    )
    kept = [p for p in people if p not in failed and p not in unfinished]
    conditions = [c.name for c in study.conditions]
    rating: dict[str, dict[str, dict[int, float]]] = {c: {i: {} for i in items} for c in conditions}
    for a in answers:
        if a["number"] in kept and a["item"] in items:
            rating[a["condition"]][a["item"]][a["number"]] = float(a["value"])
    played: dict[str, dict[str, list[float]]] = {c: {m: [] for m in MEASURES} for c in conditions}
    for g in games:
        if g["number"] in kept:
            for m in MEASURES:
                played[g["condition"]][m].append(float(g[m]))
    points = questionnaire.points
    per_condition = {
        c: {
            "participants": len({p for i in items for p in rating[c][i]}),
            "ratings": {i: _mean(list(rating[c][i].values()), (1, points)) for i in items},
            "measures": {m: _mean(played[c][m]) for m in MEASURES},
        }
        for c in conditions
    }
    paired = []
    for first, second in combinations(conditions, 2):
        for item in items:
            both = sorted(set(rating[first][item]) & set(rating[second][item]))
            x = np.array([rating[first][item][p] for p in both])
            y = np.array([rating[second][item][p] for p in both])
            test: dict[str, Any] = {"first": first, "second": second, "item": item, "n": len(both),
                                    "difference": _mean(list(x - y), (1 - points, points - 1))}  # fmt: skip
            if len(both) >= 2 and np.any(x != y):
                found = stats.wilcoxon(x, y)
                test["wilcoxon"] = {"statistic": float(found.statistic), "p": float(found.pvalue)}
            paired.append(test)
    friedman = []
    if len(conditions) >= 3:
        for item in items:
            everyone = sorted(set.intersection(*(set(rating[c][item]) for c in conditions)))
            if len(everyone) >= 2:
                columns = [[rating[c][item][p] for p in everyone] for c in conditions]
                if len({v for column in columns for v in column}) > 1:
                    found = stats.friedmanchisquare(*columns)
                    friedman.append({"item": item, "n": len(everyone), "statistic": float(found.statistic),
                                     "p": float(found.pvalue)})  # fmt: skip
    registered: dict[str, Any] = {}
    if plan is not None:
        registered["plan"] = _planned(study, plan, rating, games, kept)
    return {
        **registered,
        "study": study.file.name,
        "study_digest": study.digest,
        "questionnaire_source": questionnaire.source,
        "participants": {
            "in_data": len(people),
            "analysed": len(kept),
            "failed_attention": failed,
            "unfinished": unfinished,
        },
        "conditions": per_condition,
        "paired": paired,
        "friedman": friedman,
    }


def _mean(values: list[float], bounds: tuple[float, float] | None = None) -> dict[str, Any]:
    """Mean and 95 % t-interval (`hmarl.stats.ci95`; None where fewer than two values), clipped to
    `bounds` (a scale's), so that no interval leaves it."""
    if not values:
        return {"n": 0, "mean": None, "interval": None}
    mean = float(np.mean(values))
    half = ci95(values)
    if half is None:
        return {"n": len(values), "mean": mean, "interval": None}
    low, high = mean - half, mean + half
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return {"n": len(values), "mean": mean, "interval": [low, high]}


def scales(plan: Registration, study: StudyFile) -> dict[str, tuple[str, ...]]:
    """The plan's scales (`run.scales`: name: its items), each item one of the questionnaire's."""
    given = dict(plan.run.get("scales") or {})
    names = {i.name for i in study.questionnaire.items}
    for scale, members in given.items():
        unknown = [m for m in members if m not in names]
        if unknown:
            from hmarl.errors import ConfigError

            raise ConfigError(str(plan.file), f"run.scales.{scale}", f"not items of the questionnaire: "
                              f"{', '.join(map(str, unknown))}")  # fmt: skip
    return {str(k): tuple(str(m) for m in v) for k, v in given.items()}


def _planned(
    study: StudyFile,
    plan: Registration,
    rating: dict[str, dict[str, dict[int, float]]],
    games: list[dict[str, Any]],
    kept: list[int],
) -> dict[str, Any]:
    """The registered analysis: primary tests, reliability, order and carry-over (the module docstring)."""
    points = study.questionnaire.points
    defined = scales(plan, study)

    def score(condition: str, measure: str) -> dict[int, float]:
        """Each participant's score on `measure` (a scale's mean over its items, or an item) under
        `condition`, for those who answered every item of it."""
        members = defined.get(measure, (measure,))
        people = set.intersection(*(set(rating[condition].get(m, {})) for m in members))
        return {p: float(np.mean([rating[condition][m][p] for m in members])) for p in sorted(people)}

    def paired(hypothesis: Any) -> tuple[np.ndarray, np.ndarray]:
        first, second = (score(c, hypothesis.under) for c in hypothesis.compare)
        both = sorted(set(first) & set(second))
        return np.array([first[p] for p in both]), np.array([second[p] for p in both])

    tested = confirm(plan, paired)
    for name, hypothesis in plan.hypotheses.items():
        first, second = paired(hypothesis)
        tested["hypotheses"][name].update(
            d_z=cohens_dz(first, second),
            rank_biserial=rank_biserial(first, second),
            mean_difference=_mean(list(first - second), (1 - points, points - 1)),
        )
    conditions = [c.name for c in study.conditions]
    reliability: dict[str, dict[str, float | None]] = {}
    for scale, members in defined.items():
        reliability[scale] = {}
        for c in conditions:
            people = score(c, scale)  # who answered every item of the scale
            items = np.array([[rating[c][m][p] for m in members] for p in people])
            reliability[scale][c] = cronbach_alpha(items) if len(people) >= 2 else None
    primary = next(iter(plan.hypotheses.values())).under
    position: dict[int, list[float]] = {}
    after: dict[tuple[str, str], list[float]] = {}
    order = sorted((g for g in games if g["number"] in kept), key=lambda g: (g["number"], g["game"]))
    for k, g in enumerate(order):
        value = score(g["condition"], primary).get(g["number"])
        if value is None:
            continue
        place = sum(1 for h in order if h["number"] == g["number"] and h["game"] <= g["game"])
        position.setdefault(place, []).append(value)
        if place > 1:
            after.setdefault((g["condition"], order[k - 1]["condition"]), []).append(value)
    planned = int(plan.run.get("participants", 0) or 0)
    return {
        **tested,
        "planned_participants": planned,
        "analysed": len(kept),
        "below_plan": len(kept) < planned,
        "scales": {k: list(v) for k, v in defined.items()},
        "reliability": reliability,
        "primary_measure": primary,
        "order": {str(k): _mean(v, (1, points)) for k, v in sorted(position.items())},
        "carry_over": {f"{c} after {b}": _mean(v, (1, points)) for (c, b), v in sorted(after.items())},
    }


POWER_EFFECTS = (0.3, 0.5, 0.8)
POWER_TARGETS = (0.8, 0.9)


def power_table(plan: Registration) -> list[dict[str, Any]]:
    """The participants needed for a one-sided paired t-test (`hmarl.stats.paired_n`) per effect d_z and
    power, at the level Holm's first step gives the plan's largest family (alpha over its size), and for
    Wilcoxon's signed-rank test (n over its asymptotic relative efficiency 3/pi, rounded up)."""
    largest = max(len(members) for members in plan.families.values())
    alpha = plan.rules.alpha / largest
    rows = []
    for d in POWER_EFFECTS:
        for power in POWER_TARGETS:
            n = paired_n(d, power, alpha)
            rows.append({"d_z": d, "power": power, "alpha": alpha, "paired_t": n,
                         "wilcoxon": int(np.ceil(n / (3 / np.pi)))})  # fmt: skip
    return rows


def report(results: dict[str, Any]) -> str:
    """report.md from `analyse`'s numbers."""
    people = results["participants"]
    lines = [
        f"# Results of {results['study']}",
        "",
        f"{people['in_data']} participants in the data; {people['analysed']} analysed (failed an attention "
        f"check: {len(people['failed_attention'])}; did not finish: {len(people['unfinished'])}). Practice "
        f"games are left out. The items: {results['questionnaire_source']}.",
        "",
    ]
    if "plan" in results:
        lines += _planned_report(results["plan"])
    lines += [
        "## Ratings and in-game measures per condition (mean, 95 % t-interval over participants)"
        + (": exploratory" if "plan" in results else ""),
        "",
    ]
    conditions = results["conditions"]
    items = list(next(iter(conditions.values()))["ratings"])
    lines += table(
        ["condition", "participants", *items, *MEASURES],
        (
            [name, str(found["participants"]), *(_shown(found["ratings"][i]) for i in items),
             *(_shown(found["measures"][m]) for m in MEASURES)]
            for name, found in conditions.items()
        ),
    )  # fmt: skip
    paired = [
        [test["first"], test["second"], test["item"], str(test["n"]), _shown(test["difference"]),
         "" if (p := test.get("wilcoxon", {}).get("p")) is None else f"{p:.3g}"]
        for test in results["paired"]
    ]  # fmt: skip
    lines += [
        "",
        "## Paired comparisons of each item (participants who rated both)"
        + (": exploratory, not adjusted for multiplicity" if "plan" in results else ""),
        "",
    ]
    lines += table(["first", "second", "item", "n", "mean difference", "Wilcoxon p"], paired)
    if results["friedman"]:
        lines += ["", "## Friedman's test over every condition", ""]
        lines += table(
            ["item", "n", "chi-square", "p"],
            ([f["item"], str(f["n"]), f"{f['statistic']:.2f}", f"{f['p']:.3g}"] for f in results["friedman"]),
        )
    return "\n".join(lines) + "\n"


def _planned_report(plan: dict[str, Any]) -> list[str]:
    lines = [f"## The pre-registered analysis: {plan['title']} (registered {plan['registered']})", ""]
    if plan["below_plan"]:
        lines += [
            f"**Warning: {plan['analysed']} participants analysed, below the planned "
            f"{plan['planned_participants']}.** The primary tests below are underpowered and not the "
            "registered confirmation until the planned number is reached.",
            "",
        ]
    lines += [f"Alpha {plan['alpha']}, {plan['multiplicity']} within each family; stopping rule: "
              f"{plan['stopping']}.", ""]  # fmt: skip
    rows = []
    for name, h in plan["hypotheses"].items():
        rows.append([
            name, h["family"], h["claim"], f"{h['compare'][0]} vs {h['compare'][1]}", h["under"], h["test"],
            str(h["seeds"]), _shown(h["mean_difference"]), _number(h["d_z"]), _number(h["rank_biserial"]),
            f"{h['p']:.3g}", f"{h['p_adjusted']:.3g}", "yes" if h["supported"] else "no",
        ])  # fmt: skip
    lines += table(
        ["", "family", "hypothesis", "compared", "measure", "test", "n", "mean difference (95 %)", "d_z",
         "rank-biserial r", "p (one-sided)", "p adjusted", "supported"],
        rows,
    )  # fmt: skip
    lines += ["", "Reliability of each scale (Cronbach's alpha) per condition:", ""]
    conditions = sorted({c for found in plan["reliability"].values() for c in found})
    lines += table(
        ["scale", *conditions],
        (
            [scale, *(_number(found.get(c)) for c in conditions)]
            for scale, found in plan["reliability"].items()
        ),
    )
    measure = plan["primary_measure"]
    lines += ["", f"Order of games (the Latin square's positions) and carry-over, on {measure}:", ""]
    lines += table(["game", "mean (95 %)"], ([k, _shown(v)] for k, v in plan["order"].items()))
    lines += [""]
    lines += table(
        ["condition after condition", "mean (95 %)"], ([k, _shown(v)] for k, v in plan["carry_over"].items())
    )
    return [*lines, ""]


def _number(value: float | None) -> str:
    return "" if value is None or value != value else f"{value:.2f}"


def _shown(found: dict[str, Any]) -> str:
    if found["mean"] is None:
        return ""
    if found["interval"] is None:
        return f"{found['mean']:.2f}"
    low, high = found["interval"]
    return f"{found['mean']:.2f} ({low:.2f} to {high:.2f})"


def write(
    study: StudyFile, store: Store, out: Path, plan: Registration | None = None, *, scrubbed: bool = True
) -> dict[str, Any]:
    """Every file of the module docstring into `out`; the report's numbers. What was typed is scrubbed of
    e-mail addresses and phone numbers unless `scrubbed` is False (`hmarl.serve.export.scrub`)."""
    rows = records(store, scrubbed=scrubbed)
    out.mkdir(mode=0o700, parents=True, exist_ok=True)
    text = "".join(json.dumps(r, ensure_ascii=False) + "\n" for r in rows)
    write_text_atomic(out / "records.jsonl", text, private=True)
    for kind in ("game", "exchange", "answer"):
        _csv(out / f"{kind}s.csv", [r for r in rows if r["kind"] == kind])
    results = analyse(study, rows, plan)
    write_json_atomic(out / "report.json", results)
    text = report(results)
    write_text_atomic(out / "report.md", text)
    _figure(results, out / "ratings.png", study.questionnaire.points)
    return results


def _csv(path: Path, rows: list[dict[str, Any]]) -> None:
    columns = list(dict.fromkeys(k for r in rows for k in r if k != "kind"))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: _cell(json.dumps(v) if isinstance(v, dict | list) else v) for k, v in r.items()})
    write_text_atomic(path, buffer.getvalue(), private=True)


FORMULA = ("=", "+", "-", "@", "\t", "\r")
"""What a spreadsheet takes as the start of a formula (OWASP's list)."""


def _cell(value: Any) -> Any:
    """A cell a spreadsheet shows as text: a text that would start a formula gets a leading `'`."""
    if isinstance(value, str) and value.startswith(FORMULA):
        return "'" + value
    return value


def _figure(results: dict[str, Any], path: Path, points: int) -> None:
    plt = pyplot()
    conditions = list(results["conditions"])
    items = list(results["conditions"][conditions[0]]["ratings"])
    figure, axes = plt.subplots(figsize=(1.6 + 1.4 * len(items), 3.4))
    width = 0.8 / max(1, len(conditions))
    for k, name in enumerate(conditions):
        found = [results["conditions"][name]["ratings"][i] for i in items]
        x = np.arange(len(items)) + (k - (len(conditions) - 1) / 2) * width
        means = [f["mean"] if f["mean"] is not None else np.nan for f in found]
        errors = [
            [m - f["interval"][0] if f["interval"] else 0 for m, f in zip(means, found, strict=True)],
            [f["interval"][1] - m if f["interval"] else 0 for m, f in zip(means, found, strict=True)],
        ]
        axes.errorbar(x, means, yerr=errors, fmt="o", capsize=3, label=name)
    axes.set_xticks(np.arange(len(items)), items, rotation=20)
    axes.set_ylim(0.8, points + 0.2)  # the scale's own axis: its points, 1 to points
    axes.set_yticks(range(1, points + 1))
    axes.set_ylabel("mean rating (95 % interval)")
    axes.legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, path, dpi=120)
