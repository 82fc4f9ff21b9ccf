"""How long a participant takes: scripted participants play a study in chromium, with a pause model fixed
before measuring (not a test; docs/user-study.md, "How long a participant takes").

    python scripts/study_time.py [--study configs/studies/quiz_pilot.yaml] [--participants 3]

`hmarl serve` runs the study (its conditions' runs made absolute) on this machine, and each participant opens
the consent page in Debian's chromium, agrees, plays every game (the practice game too) and answers every
questionnaire, through the page as a person would: typing where the page asks for a reply, Continue where it
offers only that, the made-up name it offers. Their replies follow the robot's line (`reply_to`: a yes to a
yes-no question, a choice to a question with choices, ...). The pauses are not slept but added: the time of a
participant is the browser's own time (pages, server, rendering) plus, per `PAUSES`, the time to read each
robot line and gesture description, to type each reply, to press Continue, to pick a gesture for one reply
in four, and to answer each questionnaire item, and once the consent text and the instructions. It prints a
row per participant and the medians.
"""

from __future__ import annotations

import argparse
import re
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from hmarl.paths import ROOT
from tests.serving import Server

PAUSES = {
    "read_word": 0.25,  # seconds per word read (240 words a minute)
    "type_char": 0.3,  # seconds per character typed (about 40 words a minute)
    "think": 1.5,  # seconds to decide what to type, per typed reply
    "continue": 0.8,  # seconds to press Continue once the line is read
    "gesture": 2.5,  # seconds to pick a gesture, for one reply in four
    "item": 4.0,  # seconds per questionnaire item
}
"""The pause model, fixed before the first measurement."""
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"]


def reply_to(said: str, name: str | None) -> str:
    """What a cooperative participant types after the robot's line `said`."""
    line = said.lower()
    rules = (
        ("what is your question", "What is the capital of Italy: Rome, Milan or Turin?"),
        ("what are the choices", "Rome, Milan or Turin"),
        ("what was the right answer", "Rome"),
        ("my answer is", "correct"),
        ("another choice", "2"),
        ("choice", "1"),
        ("ask me questions or shall i ask you", "you ask me"),
        ("stop", "no"),
        ("did you like", "yes"),
    )
    if name is not None:
        return f"My name is {name}"
    for words, answer in rules:
        if words in line:
            return answer
    return "yes" if "?" in said else "ok"


def words(text: str) -> int:
    return len(re.findall(r"\S+", text))


def participant(url: str, chromium: str, index: int) -> dict[str, float]:
    from playwright.sync_api import sync_playwright

    paused = replies = continues = typed = 0.0
    began = time.perf_counter()
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, args=FLAGS)
        page = browser.new_context(viewport={"width": 390, "height": 844}).new_page()
        page.goto(url)
        paused += words(page.locator(".consent").inner_text()) * PAUSES["read_word"]
        page.click("#agree")
        page.wait_for_selector("form.reply")
        paused += words(page.locator(".instructions").inner_text()) * PAUSES["read_word"]
        while not page.locator(".code").count():
            if page.locator("form.questionnaire").count():
                names = "fs => fs.map(f => f.querySelector('input').name)"
                items = page.eval_on_selector_all("fieldset", names)
                for item in items:
                    page.check(f'input[name="{item}"][value="3"]')
                paused += len(items) * PAUSES["item"]
                with page.expect_response(lambda r: r.url.endswith("/answer")):
                    page.click("form.questionnaire button.primary")
                page.wait_for_selector("form.reply, .code")
                continue
            said = page.locator(".said").inner_text()
            caption = page.locator(".robot figcaption").inner_text()
            paused += (words(said) + words(caption)) * PAUSES["read_word"]
            if page.locator("#reply").count():
                hint = page.locator("#name-hint button")
                text = reply_to(said, hint.inner_text() if hint.count() else None)
                page.fill("#reply", text)
                paused += PAUSES["think"] + len(text) * PAUSES["type_char"]
                typed += 1
            else:
                paused += PAUSES["continue"]
                continues += 1
            if int(replies) % 4 == 3:
                page.click("button.gesture >> nth=1")
                paused += PAUSES["gesture"]
            with page.expect_response(lambda r: r.url.endswith("/reply")):
                page.click("#send")
            page.wait_for_selector("#send:enabled, form.questionnaire, .code")
            replies += 1
        browser.close()
    browser_time = time.perf_counter() - began
    return {"participant": index, "replies": replies, "typed": typed, "continues": continues,
            "browser_s": browser_time, "pauses_s": paused,
            "total_min": (browser_time + paused) / 60}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default=str(ROOT / "configs" / "studies" / "quiz_pilot.yaml"))
    parser.add_argument("--participants", type=int, default=3)
    args = parser.parse_args()
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    study = Path(args.study).resolve()
    text = study.read_text(encoding="utf-8")

    def absolute(found: re.Match[str]) -> str:
        return f"{found.group(1)}: {(study.parent / found.group(2)).resolve()}"

    text = re.sub(r"(run|handcoded): (\.[^,}\s]*)", absolute, text)
    with tempfile.TemporaryDirectory() as home:
        (Path(home) / "study.yaml").write_text(text, encoding="utf-8")
        server = Server(Path(home)).start()
        try:
            rows = [participant(server.url, chromium, i) for i in range(args.participants)]
        finally:
            server.stop()
    print(f"study: {study.name}; pause model: {PAUSES}")
    print("| participant | replies | typed | Continue | browser (s) | pauses (s) | total (min) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['participant']} | {r['replies']:.0f} | {r['typed']:.0f} | {r['continues']:.0f} | "
              f"{r['browser_s']:.0f} | {r['pauses_s']:.0f} | {r['total_min']:.1f} |")  # fmt: skip
    print(f"median: {statistics.median(r['replies'] for r in rows):.0f} replies, "
          f"{statistics.median(r['total_min'] for r in rows):.1f} minutes")  # fmt: skip


if __name__ == "__main__":
    main()
