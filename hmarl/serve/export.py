"""The study's data as records, pseudonymous: participants appear by their pseudonym (never their token) and
their check code, and nothing is kept of them beyond what the study file's `collect` declares: what they
typed, the gestures they picked, their answers, the times (to the second), and, with `arrival: link`, the id
their link gave (and the platform's study and session ids, with `platform_ids`). A withdrawn participant is in
no record: their rows are gone.

What they typed goes through `scrub` unless told otherwise: e-mail addresses and phone numbers become
`[email]` and `[phone]`, whatever the consent asked, since people type them anyway."""

from __future__ import annotations

import json
import re
from typing import Any

from hmarl.serve.store import Store

EMAIL = re.compile(r"[A-Za-z0-9._%+-]+(?:@|\s+at\s+)[A-Za-z0-9-]+(?:(?:\.|\s+dot\s+)[A-Za-z0-9-]+)+", re.I)
PHONE = re.compile(r"(?<![\w+(])[+(]?\d(?:[\s().-]*\d){6,}(?!\w)")
"""A phone number: seven digits or more, with the spaces, dots, dashes and brackets people write between."""
TIMES = ("started_at", "ended_at", "shown_at", "replied_at", "answered_at")


def scrub(text: str) -> str:
    """`text` with its e-mail addresses and phone numbers replaced by `[email]` and `[phone]`."""
    return PHONE.sub("[phone]", EMAIL.sub("[email]", text))


def records(store: Store, *, scrubbed: bool = True) -> list[dict[str, Any]]:
    """One record per game (`kind: game`), per input (`kind: exchange`) and per answer (`kind: answer`), in
    the order of participants, games and inputs; times to the second, what was typed scrubbed (`scrub`)
    unless `scrubbed` is False."""
    collect = store.study.collect
    people = {row["id"]: row for row in store.rows("participants")}
    games = {row["id"]: row for row in store.rows("games")}
    found: list[dict[str, Any]] = []

    def whose(game: dict[str, Any]) -> dict[str, Any]:
        person = people[game["participant_id"]]
        shown = {"participant": person["pseudonym"], "number": person["number"],
                 "check_code": person["check_code"]}  # fmt: skip
        if person["external_id"] is not None:
            shown["external_id"] = person["external_id"]
        if person["platform"] and "platform_ids" in collect:
            shown |= json.loads(person["platform"])
        return {
            **shown,
            "game": game["position"],
            "condition": game["condition"],
            "practice": game["practice"],
        }

    def add(record: dict[str, Any]) -> None:
        for name in TIMES:
            if name in record:
                if "times" not in collect:
                    del record[name]
                elif record[name] is not None:
                    record[name] = int(record[name])
        found.append(record)

    for game in sorted(games.values(), key=lambda g: (people[g["participant_id"]]["number"], g["position"])):
        add(
            {"kind": "game", **whose(game), "seed": game["seed"], "started_at": game["started_at"],
             "ended_at": game["ended_at"], "ended": game["ended"], "turns": game["turns"],
             "reward": game["reward"],
             "imitations": game["imitations"]}
        )  # fmt: skip
    for row in sorted(store.rows("exchanges"), key=lambda r: r["id"]):
        game = games[row["game_id"]]
        outcome = json.loads(row["outcome"])
        add(
            {"kind": "exchange", **whose(game), "seq": row["seq"], "turn": row["turn"],
             "robot_act": outcome.get("robot_act"), "robot_gesture": outcome.get("gesture"),
             "text": scrub(row["text"]) if scrubbed else row["text"],
             "gesture": row["gesture"], "understood": outcome.get("understood"),
             "confidence": outcome.get("confidence"), "reward": outcome.get("reward"),
             "components": outcome.get("components"), "shown_at": row["shown_at"],
             "replied_at": row["replied_at"]}
        )  # fmt: skip
    for row in store.rows("answers"):
        game = games[row["game_id"]]
        add(
            {"kind": "answer", **whose(game), "item": row["item"], "value": row["value"],
             "shown_at": row["shown_at"], "answered_at": row["answered_at"]}
        )  # fmt: skip
    return found
