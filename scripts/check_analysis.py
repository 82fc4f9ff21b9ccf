"""The pre-registered analysis checked before people (issue 39; docs/user-study.md, "The analysis, checked"):
simulated participants answer through the HTTP API with a known effect, and `hmarl results`'s analysis of each
simulated study is held to the power analysis. Not a test (it takes minutes); it prints a table.

    python scripts/check_analysis.py [--studies 200] [--participants 36] [--d 0.5] [--seed 0]

One `hmarl serve` runs the pilot study (configs/studies/quiz_pilot.yaml, with its pre-registration), its
conditions' runs copied with a step cap of 2, so that a game ends (`cut`) after two exchanges: the analysis
reads the questionnaires, not the games, and short games make thousands of participants affordable. Each
participant arrives, plays every game through the API as the page would (Continue where the robot expects only
an acknowledgement, the made-up name where it asks for one, else "yes"), and answers each questionnaire from a
known model: a person's own level N(0, 0.6), plus the condition's shift (verbal-only 0, hand-coded s, learnt
and online 2s), plus N(0, 0.8) per item, rounded onto the 5-point scale, the attention check answered right.
`s` is set (by bisection on 400,000 simulated people) so that the true d_z of the primary measure (the mean of
the five Godspeed items) between hand-coded and verbal-only, and between learnt and hand-coded, is `--d`; the
true mean difference is kept to check the intervals' coverage. Under the null every shift is 0.

The participants are taken in blocks of `--participants` consecutive arrivals, one simulated study each (the
Latin square's rows cycle with the arrivals, so each block is balanced when its size is a multiple of 4), and
each study's records (the export's, through the API's `/admin/export.jsonl`) are analysed by the plan
(`hmarl.serve.results.analyse`). It prints, per scenario, each primary hypothesis's rejection rate (Holm-
adjusted p below alpha), the power the power analysis gives (a one-sided paired t at alpha over the family's
size, with n over Wilcoxon's efficiency 3/pi), and the share of 95 % intervals of the mean difference that
cover the true one.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from hmarl.paths import CONFIGS, ROOT
from hmarl.registration import read_registration
from hmarl.serve import results
from hmarl.serve.order import games_of
from hmarl.serve.studyfile import read_study
from hmarl.stats import paired_power
from tests.serving import SECRET, Participant, Server

PILOT = CONFIGS / "studies" / "quiz_pilot.yaml"
PLAN = CONFIGS / "studies" / "quiz_pilot.plan.yaml"
PERSON, ITEM = 0.6, 0.8
SHIFTS = {"verbal_only": 0.0, "handcoded": 1.0, "learnt": 2.0, "online": 2.0}
"""Each condition's shift, in units of `s`."""
SCALE = ("competent", "knowledgeable", "responsible", "intelligent", "sensible")


def answers(level: float, shift: float, rng: np.random.Generator, items: list[str]) -> dict[str, int]:
    found = {}
    for item in items:
        value = 3 if item == "attention" else round(3.0 + level + shift + rng.normal(0.0, ITEM))
        found[item] = int(np.clip(value, 1, 5))
    return found


def true_effect(s: float, people: int = 400_000, seed: int = 12345) -> tuple[float, float]:
    """The true mean and d_z of the scale score's difference between two conditions `s` apart."""
    rng = np.random.default_rng(seed)
    level = rng.normal(0.0, PERSON, people)

    def score(shift: float) -> np.ndarray:
        raw = 3.0 + level[:, None] + shift + rng.normal(0.0, ITEM, (people, len(SCALE)))
        return np.asarray(np.clip(np.round(raw), 1, 5).mean(axis=1))

    difference = score(s) - score(0.0)
    return float(difference.mean()), float(difference.mean() / difference.std(ddof=1))


def calibrated(d: float) -> tuple[float, float]:
    """The shift `s` whose true d_z is `d`, and its true mean difference."""
    low, high = 0.0, 3.0
    for _ in range(30):
        middle = (low + high) / 2
        if true_effect(middle)[1] < d:
            low = middle
        else:
            high = middle
    s = (low + high) / 2
    return s, true_effect(s)[0]


class Arrivals:
    """Arrivals one at a time, so that the k-th is participant number k, whose conditions, in order, the
    study's counterbalancing gives (the page does not say them: the simulated person is told, to plant the
    effect)."""

    def __init__(self) -> None:
        self.lock, self.count = threading.Lock(), 0

    def arrive(self, person: Participant) -> tuple[dict[str, Any], int, list[str]]:
        study = read_study(PILOT)
        with self.lock:
            view, number = person.arrive(), self.count
            self.count += 1
        names = [c.name for c in study.conditions]
        practice = [study.practice] if study.practice else []
        return view, number, practice + games_of(names, study.games, study.order, number, study.seed)


def run_participant(url: str, shift_unit: float, seed: int, arrivals: Arrivals) -> None:
    """One simulated participant, whose answers come from a generator of their number's: the same whatever
    the threads' order, so that a seeded check is reproducible."""
    person = Participant(url)
    view, number, conditions = arrivals.arrive(person)
    rng = np.random.default_rng([seed, number])
    level = rng.normal(0.0, PERSON)
    answered = 0
    while view["phase"] != "done":
        if view["phase"] == "game":
            text = f"My name is {view['made_up_name']}" if view.get("made_up_name") else "yes"
            status, view = person.call(
                f"/api/s/{person.token}/reply", {"text": "" if view["acknowledge"] else text, "gesture": ""}
            )
        else:
            items = [i["name"] for i in view["items"]]
            shift = SHIFTS[conditions[answered]] * shift_unit
            answered += 1
            status, view = person.call(
                f"/api/s/{person.token}/answer", {"answers": answers(level, shift, rng, items)}
            )
        assert status == 200, view


def scenario(url: str, studies: int, n: int, shift: float, seed: int, workers: int = 6) -> None:
    people = studies * n
    queue = list(range(people))
    lock = threading.Lock()
    arrivals = Arrivals()

    def work() -> None:
        while True:
            with lock:
                if not queue:
                    return
                queue.pop(0)
            run_participant(url, shift, seed, arrivals)

    threads = [threading.Thread(target=work) for _ in range(workers)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()


def check(studies: int, n: int, d: float, seed: int) -> list[dict[str, Any]]:
    study, plan = read_study(PILOT), read_registration(PLAN)
    s, true_difference = calibrated(d)
    rows = []
    with tempfile.TemporaryDirectory() as home:
        run = Path(home) / "run"
        shutil.copytree(ROOT / "checkpoints" / "quiz_short_joint", run)
        for name in ("config.yaml", "run.json"):  # paths made absolute, and the step cap 2
            config = (run / name).read_text(encoding="utf-8").replace("../../configs", str(CONFIGS))
            config = config.replace("max_steps: 200", "max_steps: 2").replace(
                '"max_steps": 200', '"max_steps": 2'
            )
            (run / name).write_text(config, encoding="utf-8")
        text = PILOT.read_text(encoding="utf-8").replace("../../checkpoints/quiz_short_joint", str(run))
        text = text.replace("../baselines/", f"{CONFIGS / 'baselines'}/") + "arrivals_per_hour: 1000000\n"
        for name, shift, truth in (("effect", s, true_difference), ("null", 0.0, 0.0)):
            where = Path(home) / name
            where.mkdir()
            (where / "study.yaml").write_text(text, encoding="utf-8")
            server = Server(where).start()
            began = time.perf_counter()
            try:
                scenario(server.url, studies, n, shift, seed + (0 if name == "effect" else 1))
                request = urllib.request.Request(
                    f"{server.url}/admin/export.jsonl", headers={"Authorization": f"Bearer {SECRET}"}
                )
                with urllib.request.urlopen(request, timeout=600) as response:
                    records = [json.loads(line) for line in response.read().decode("utf-8").splitlines()]
            finally:
                server.stop()
            wall = time.perf_counter() - began
            supported = {h: 0 for h in plan.families["primary"]}
            covered = {h: 0 for h in plan.families["primary"]}
            for k in range(studies):
                block = [r for r in records if k * n <= r["number"] < (k + 1) * n]
                found = results.analyse(study, block, plan)["plan"]["hypotheses"]
                for h in supported:
                    supported[h] += bool(found[h]["supported"])
                    interval = found[h]["mean_difference"]["interval"]
                    covered[h] += bool(interval is not None and interval[0] <= truth <= interval[1])
            largest = max(len(m) for m in plan.families.values())
            expected = paired_power(d, math.floor(n * 3 / math.pi), plan.rules.alpha / largest)
            for h in supported:
                rows.append({"scenario": name, "hypothesis": h, "studies": studies, "n": n,
                             "rejected": supported[h] / studies,
                             "power_analysis": expected if shift else None,
                             "covered": covered[h] / studies, "true_difference": truth, "seconds": wall,
                             "s": shift})  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--studies", type=int, default=200)
    parser.add_argument("--participants", type=int, default=36)
    parser.add_argument("--d", type=float, default=0.5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = check(args.studies, args.participants, args.d, args.seed)
    print(
        f"{args.studies} simulated studies of {args.participants} participants each, per scenario; planted "
        f"d_z {args.d} (shift s = {rows[0]['s']:.3f}, true mean difference {rows[0]['true_difference']:.3f})"
    )
    print(
        "| scenario | hypothesis | rejected (Holm p < alpha) | power analysis | 95 % interval covers the "
        "truth |"
    )
    print("|---|---|---|---|---|")
    for r in rows:
        expected = "" if r["power_analysis"] is None else f"{r['power_analysis']:.2f}"
        print(
            f"| {r['scenario']} | {r['hypothesis']} | {r['rejected']:.3f} | {expected} | {r['covered']:.3f} |"
        )
    print(f"({rows[0]['seconds']:.0f} s and {rows[-1]['seconds']:.0f} s through the API)")


if __name__ == "__main__":
    main()
