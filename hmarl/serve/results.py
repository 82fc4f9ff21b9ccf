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
from hmarl.serve.export import records
from hmarl.serve.store import Store
from hmarl.serve.studyfile import StudyFile
from hmarl.stats import ci95

MEASURES = ("reward", "imitations", "turns")


def analyse(study: StudyFile, rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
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
    per_condition = {
        c: {
            "participants": len({p for i in items for p in rating[c][i]}),
            "ratings": {i: _mean(list(rating[c][i].values())) for i in items},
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
                                    "difference": _mean(list(x - y))}  # fmt: skip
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
    return {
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


def _mean(values: list[float]) -> dict[str, Any]:
    """Mean and 95 % t-interval (`hmarl.stats.ci95`; None where fewer than two values)."""
    if not values:
        return {"n": 0, "mean": None, "interval": None}
    mean = float(np.mean(values))
    half = ci95(values)
    return {"n": len(values), "mean": mean, "interval": None if half is None else [mean - half, mean + half]}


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
        "## Ratings and in-game measures per condition (mean, 95 % t-interval over participants)",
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
    lines += ["", "## Paired comparisons (participants who rated both)", ""]
    lines += table(["first", "second", "item", "n", "mean difference", "Wilcoxon p"], paired)
    if results["friedman"]:
        lines += ["", "## Friedman's test over every condition", ""]
        lines += table(
            ["item", "n", "chi-square", "p"],
            ([f["item"], str(f["n"]), f"{f['statistic']:.2f}", f"{f['p']:.3g}"] for f in results["friedman"]),
        )
    return "\n".join(lines) + "\n"


def _shown(found: dict[str, Any]) -> str:
    if found["mean"] is None:
        return ""
    if found["interval"] is None:
        return f"{found['mean']:.2f}"
    low, high = found["interval"]
    return f"{found['mean']:.2f} ({low:.2f} to {high:.2f})"


def write(study: StudyFile, store: Store, out: Path) -> dict[str, Any]:
    """Every file of the module docstring into `out`; the report's numbers."""
    rows = records(store)
    out.mkdir(parents=True, exist_ok=True)
    text = "".join(json.dumps(r, ensure_ascii=False) + "\n" for r in rows)
    write_text_atomic(out / "records.jsonl", text, private=True)
    for kind in ("game", "exchange", "answer"):
        _csv(out / f"{kind}s.csv", [r for r in rows if r["kind"] == kind])
    results = analyse(study, rows)
    write_json_atomic(out / "report.json", results)
    text = report(results)
    write_text_atomic(out / "report.md", text)
    _figure(results, out / "ratings.png")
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


def _figure(results: dict[str, Any], path: Path) -> None:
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
        axes.bar(x, means, width, yerr=errors, capsize=3, label=name)
    axes.set_xticks(np.arange(len(items)), items, rotation=20)
    axes.set_ylabel("mean rating (95 % interval)")
    axes.legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, path, dpi=120)
