"""The user study's server under load: reply times of simulated participants at once (not a test; machines are
noisy, so compare only rows of one run).

    python scripts/bench_serve.py [--participants 50] [--replies 40] [--pauses 0.5,1.5 0,0]
                                  [--conditions pilot]

For each pause range, `hmarl serve` is started on a fresh study (the shipped policy; `--conditions two`:
learnt and verbal-only gestures, two games each; `pilot`, the default: the pilot study's four, learnt,
hand-coded, verbal-only and online, four games each) and every participant arrives, then sends `--replies`
replies, waiting a random time in the range
before each (0,0: back to back, which measures the server's throughput more than what a participant waits).
The replies are a game's (the lines of the tests, which the robot understands, each with a gesture), so that
the games go on as a person's would: 40 is about both games. A participant whose game ends answers its
questionnaire (not timed) and plays the next. It prints, per row, the replies sent, their median, 95th
percentile and worst time, and the replies per second the server sustained.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.serving import REPLIES, RUN, Participant, Server, study_text

ANSWERS = {"performance": 4, "check": 3}


CONDITIONS = {
    "two": f"  learnt: {{run: {RUN}}}\n  silent: {{run: {RUN}, gestures: verbal_only}}\n",
    "pilot": f"  learnt: {{run: {RUN}}}\n  handcoded: {{run: {RUN}, gestures: handcoded}}\n"
    f"  verbal_only: {{run: {RUN}, gestures: verbal_only}}\n  online: {{run: {RUN}, online: true}}\n",
}
"""The studies measured: the conditions of configs/studies/quiz_pilot.yaml, or two without an online one."""


def measure(
    participants: int, replies: int, pauses: tuple[float, float], conditions: str
) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as home:
        (Path(home) / "study.yaml").write_text(
            study_text(CONDITIONS[conditions], f"arrivals_per_hour: {max(60, participants)}\n"),
            encoding="utf-8",
        )
        server = Server(Path(home)).start()
        people = [Participant(server.url) for _ in range(participants)]
        times: list[float] = []
        lock = threading.Lock()

        def play(i: int, person: Participant) -> None:
            wait = random.Random(i)
            view = person.arrive()
            for k in range(replies):
                if view["phase"] == "questionnaire":
                    status, view = person.call(f"/api/s/{person.token}/answer", {"answers": ANSWERS})
                    assert status == 200, view
                if view["phase"] != "game":
                    break
                gestures = [g["name"] for g in view["gestures"]]
                time.sleep(wait.uniform(*pauses))
                began = time.perf_counter()
                view = person.reply(REPLIES[(i + k) % len(REPLIES)], gestures[(3 * k) % len(gestures)])
                with lock:
                    times.append(time.perf_counter() - began)

        began = time.perf_counter()
        threads = [threading.Thread(target=play, args=(i, p)) for i, p in enumerate(people)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        wall = time.perf_counter() - began
        server.stop()
    found = np.array(times)
    return {
        "replies": len(found),
        "median": float(np.median(found)),
        "p95": float(np.percentile(found, 95)),
        "worst": float(found.max()),
        "per_second": len(found) / wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=50)
    parser.add_argument("--replies", type=int, default=40)
    parser.add_argument(
        "--pauses", nargs="+", default=["0.5,1.5", "0,0"], help="pause ranges LOW,HIGH (seconds)"
    )
    parser.add_argument("--conditions", choices=sorted(CONDITIONS), default="pilot")
    args = parser.parse_args()
    names = [line.split(":")[0].strip() for line in CONDITIONS[args.conditions].splitlines()]
    print(f"conditions: {args.conditions} ({', '.join(names)})")
    print(
        "| participants at once | pause before a reply (s) | replies | median (ms) | 95th percentile (ms) | "
        "worst (ms) | replies/s |\n|---|---|---|---|---|---|---|"
    )
    for text in args.pauses:
        low, high = (float(x) for x in text.split(","))
        row = measure(args.participants, args.replies, (low, high), args.conditions)
        print(
            f"| {args.participants} | {low:g} to {high:g} | {row['replies']} | {row['median'] * 1e3:.0f} | "
            f"{row['p95'] * 1e3:.0f} | {row['worst'] * 1e3:.0f} | {row['per_second']:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
