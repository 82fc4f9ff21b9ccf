"""The study in a real browser: Playwright drives Debian's chromium against `hmarl serve` on this machine. Two
participants play their games to the end, one reloads mid-game, both answer every questionnaire and get the
code; the export then holds exactly what they typed and picked. Screenshots of a gesture and of the
questionnaire are saved (`HMARL_SCREENSHOTS=DIR` keeps them there).

`make test` (and so CI, which runs as root) installs chromium when it is missing; on a machine without it and
without root, this test is skipped with one line naming the package."""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.serving import REPLIES, RUN, Server, study_text

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
if CHROMIUM is None:
    if os.geteuid() == 0:
        raise RuntimeError(
            "chromium is missing: make test installs Debian's chromium package (apt-get install chromium)"
        )
    pytest.skip("needs Debian's chromium package (apt-get install chromium)", allow_module_level=True)

from playwright.sync_api import Page, sync_playwright  # noqa: E402

GESTURES = ["", "NodYes", "Hello", "Thinking", "OpenLeftArm"]
STUDY = study_text(f"  learnt: {{run: {RUN}}}\n  silent: {{run: {RUN}, gestures: verbal_only}}\n")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.fixture
def server(tmp_path: Path) -> Iterator[str]:
    (tmp_path / "study.yaml").write_text(STUDY, encoding="utf-8")
    running = Server(tmp_path).start()
    yield running.url
    running.stop()


def _play_game(page: Page, typed: list[tuple[str, str]], *, reload_at: int | None = None) -> None:
    """Reply until the questionnaire shows, recording every (text, gesture) sent."""
    while page.locator("form.reply").count():
        if reload_at is not None and len(typed) == reload_at:
            before = page.locator(".history li").count()
            page.reload()
            page.wait_for_selector("form.reply")
            assert page.locator(".history li").count() == before  # the game continues where it was
        k = len(typed)
        text, gesture = REPLIES[k % len(REPLIES)], GESTURES[k % len(GESTURES)]
        if page.locator("#reply").count():
            page.fill("#reply", text)
        else:  # a line that expects only an acknowledgement: Continue sends the empty reply
            assert page.locator("#send").inner_text() == "Continue"
            text = ""
        page.click(f'button.gesture[data-gesture="{gesture}"]')
        with page.expect_response(lambda r: r.url.endswith("/reply")) as response:
            page.click("form.reply button.primary")
        assert response.value.status == 200
        typed.append((text, gesture))
        # the next reply form, its button enabled again, or the questionnaire; a selector, not a JavaScript
        # predicate, which the page's Content-Security-Policy (no 'unsafe-eval') may refuse to evaluate
        page.wait_for_selector("form.reply button.primary:enabled, form.questionnaire")
        assert len(typed) < 150, "the game did not end"


def _answer(page: Page, values: dict[str, int]) -> None:
    page.wait_for_selector("form.questionnaire")
    for name, value in values.items():
        page.check(f'input[name="{name}"][value="{value}"]')
    with page.expect_response(lambda r: r.url.endswith("/answer")) as response:
        page.click("form.questionnaire button.primary")
    assert response.value.status == 200


@pytest.mark.slow
def test_two_participants_play_to_the_end_in_chromium_and_the_data_hold_exactly_that(
    server: str, tmp_path: Path
) -> None:
    shots = Path(os.environ.get("HMARL_SCREENSHOTS", tmp_path / "screenshots"))
    shots.mkdir(parents=True, exist_ok=True)
    played: dict[str, list[tuple[str, str]]] = {}
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        for who, reload_at in (("first", 5), ("second", None)):
            page = browser.new_context(viewport={"width": 900, "height": 1000}).new_page()
            page.goto(server)
            page.click("#agree")
            page.wait_for_url("**/s/*")
            page.wait_for_selector("#reply")
            assert page.locator(".said").inner_text().startswith("Hi")
            if who == "first":  # the robot's first gesture, and a reply being typed
                assert (
                    page.locator(".robot figcaption").inner_text()
                    == "The robot waves hello with the right hand"
                )
                page.fill("#reply", "My name is Ana")
                page.click('button.gesture[data-gesture="Hello"]')
                page.screenshot(path=str(shots / "game.png"), full_page=True)
            typed: list[tuple[str, str]] = []
            for game in range(2):
                _play_game(page, typed, reload_at=reload_at if game == 0 else None)
                if who == "first" and game == 0:
                    page.check('input[name="performance"][value="4"]')
                    page.screenshot(path=str(shots / "questionnaire.png"), full_page=True)
                _answer(page, {"performance": 4 - game, "check": 3})
            page.wait_for_selector(".code")
            assert page.locator(".code").inner_text() == "SERVE-OK"
            played[who] = typed
        browser.close()
    records = Server(tmp_path, port=int(server.rsplit(":", 1)[1])).export()
    exchanges = [r for r in records if r["kind"] == "exchange"]
    by_person: dict[int, list[tuple[str, str]]] = {}
    for r in exchanges:
        by_person.setdefault(r["number"], []).append((r["text"], r["gesture"]))
    assert by_person == {0: played["first"], 1: played["second"]}
    answers = sorted(
        (r["number"], r["game"], r["item"], r["value"]) for r in records if r["kind"] == "answer"
    )
    assert answers == sorted(
        (n, g, item, v) for n in (0, 1) for g in (0, 1) for item, v in (("performance", 4 - g), ("check", 3))
    )
    games = [r for r in records if r["kind"] == "game"]
    assert len(games) == 4 and all(g["ended"] == "finished" for g in games)
    assert {(g["number"], g["condition"]) for g in games} == {
        (0, "learnt"),
        (0, "silent"),
        (1, "silent"),
        (1, "learnt"),
    }
    assert (shots / "game.png").stat().st_size > 10_000 and (
        shots / "questionnaire.png"
    ).stat().st_size > 10_000


SERIOUS = ("serious", "critical")


def _axe(page: Page, where: str) -> None:
    """axe-core on the page as it is: no serious or critical violation."""
    from axe_playwright_python.sync_playwright import Axe  # type: ignore[import-untyped]

    found = Axe().run(page)
    bad = [v for v in found.response["violations"] if v["impact"] in SERIOUS]
    assert not bad, f"{where}: " + "; ".join(f"{v['id']}: {v['help']}" for v in bad)


def _ratio(first: str, second: str) -> float:
    """WCAG's contrast ratio of two CSS colours `rgb(r, g, b)`."""

    def luminance(colour: str) -> float:
        r, g, b = (int(x) / 255 for x in re.findall(r"\d+", colour)[:3])
        linear = [c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4 for c in (r, g, b)]
        return 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]

    low, high = sorted((luminance(first), luminance(second)))
    return (high + 0.05) / (low + 0.05)


def _style(page: Page, selector: str, prop: str) -> str:
    return str(page.eval_on_selector(selector, f"e => getComputedStyle(e).{prop}"))


def _wide(page: Page) -> int:
    return int(page.evaluate("document.documentElement.scrollWidth"))


@pytest.mark.slow
def test_on_a_phone_every_page_fits_and_passes_axe_core_and_the_direct_checks(server: str) -> None:
    """At 390 x 844 and at 360 px: no horizontal scrolling, both ends of every scale on screen, axe-core
    without a serious or critical violation on every page, and asserted directly: the contrast of text and
    borders, each scale's end labels tied to its end inputs, one live region announcing each robot line once,
    and at most two Tab presses from the reply box to Send through the gesture group."""
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_context(viewport={"width": 390, "height": 844}).new_page()
        page.goto(server)
        _axe(page, "consent")
        page.click("#agree")
        page.wait_for_selector("form.reply")
        _axe(page, "game")
        for width in (390, 360):
            page.set_viewport_size({"width": width, "height": 844})
            assert _wide(page) <= width, f"the game is {_wide(page)} px wide at {width}"
        assert _ratio(_style(page, "#send", "color"), _style(page, "#send", "backgroundColor")) >= 4.5
        assert _ratio(_style(page, ".progress", "color"), _style(page, "html", "backgroundColor")) >= 4.5
        assert (
            _ratio(_style(page, "#reply", "borderTopColor"), _style(page, ".reply", "backgroundColor")) >= 3
        )
        assert page.locator("[aria-live]").count() == 1
        said = page.locator(".said").inner_text()
        assert page.locator("#announce").inner_text() == f"Robot: {said}"
        page.focus("#reply")
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.getAttribute('role')") == "radio"
        page.keyboard.press("ArrowRight")
        chosen = page.evaluate("document.activeElement.dataset.gesture")
        assert (
            chosen
            and page.locator(f'button.gesture[data-gesture="{chosen}"]').get_attribute("aria-checked")
            == "true"
        )
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.id") == "send"
        names = page.eval_on_selector_all("button.gesture", "bs => bs.map(b => b.innerText.trim())")
        assert len(names) == len(set(names))  # one accessible name per gesture, none twice
        assert page.locator("button.gesture img[alt='']").count() == len(names)
        announced = []
        typed: list[tuple[str, str]] = []
        for _ in range(3):
            if page.locator("#reply").count():
                page.fill("#reply", REPLIES[len(typed)])
            with page.expect_response(lambda r: r.url.endswith("/reply")):
                page.click("#send")
            page.wait_for_selector("#send:enabled, form.questionnaire")
            typed.append(("", ""))
            announced.append(page.locator("#announce").inner_text())
            assert announced[-1] == f"Robot: {page.locator('.said').inner_text()}"
        page.set_viewport_size({"width": 390, "height": 844})
        if page.locator(
            "#send"
        ).count():  # past the instructions: the robot, the reply and Send in one screen
            bottom = page.eval_on_selector("#send", "e => e.getBoundingClientRect().bottom + window.scrollY")
            assert bottom <= 844, f"Send is {bottom:.0f} px down"
        _play_game(page, typed)
        page.wait_for_selector("form.questionnaire")
        _axe(page, "questionnaire")
        for width in (390, 360):
            page.set_viewport_size({"width": width, "height": 844})
            assert _wide(page) <= width, f"the questionnaire is {_wide(page)} px wide at {width}"
            for box in page.eval_on_selector_all(
                ".scale .end", "es => es.map(e => e.getBoundingClientRect().right)"
            ):
                assert box <= width
        for scale in page.eval_on_selector_all(
            ".scale",
            "ss => ss.map(s => [...s.querySelectorAll('input')]"
            ".map(i => i.getAttribute('aria-describedby')))",
        ):
            ends = page.eval_on_selector_all(".scale .end", "es => es.map(e => e.id)")
            assert scale[0] in ends and scale[-1] in ends and all(d is None for d in scale[1:-1])
        _answer(page, {"performance": 4, "check": 3})
        _play_game(page, typed)
        _answer(page, {"performance": 3, "check": 3})
        page.wait_for_selector(".code")
        _axe(page, "done")
        assert _wide(page) <= 360
        browser.close()
