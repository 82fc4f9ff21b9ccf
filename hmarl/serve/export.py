"""The study's data as records, pseudonymous: participants appear by their pseudonym (never their token), and
nothing is kept of them beyond what they typed, the gestures they picked, their answers and the times, and,
with `arrival: link`, the id their link gave. A withdrawn participant is in no record: their rows are gone."""

from __future__ import annotations

import json
from typing import Any

from hmarl.serve.store import Store


def records(store: Store) -> list[dict[str, Any]]:
    """One record per game (`kind: game`), per input (`kind: exchange`) and per answer (`kind: answer`), in
    the order of participants, games and inputs."""
    people = {row["id"]: row for row in store.rows("participants")}
    games = {row["id"]: row for row in store.rows("games")}
    found: list[dict[str, Any]] = []

    def whose(game: dict[str, Any]) -> dict[str, Any]:
        person = people[game["participant_id"]]
        shown = {"participant": person["pseudonym"], "number": person["number"]}
        if person["external_id"] is not None:
            shown["external_id"] = person["external_id"]
        return {
            **shown,
            "game": game["position"],
            "condition": game["condition"],
            "practice": game["practice"],
        }

    for game in sorted(games.values(), key=lambda g: (people[g["participant_id"]]["number"], g["position"])):
        found.append(
            {"kind": "game", **whose(game), "seed": game["seed"], "started_at": game["started_at"],
             "ended_at": game["ended_at"], "ended": game["ended"], "turns": game["turns"],
             "reward": game["reward"],
             "imitations": game["imitations"]}
        )  # fmt: skip
    for row in sorted(store.rows("exchanges"), key=lambda r: r["id"]):
        game = games[row["game_id"]]
        outcome = json.loads(row["outcome"])
        found.append(
            {"kind": "exchange", **whose(game), "seq": row["seq"], "turn": row["turn"],
             "robot_act": outcome.get("robot_act"), "robot_gesture": outcome.get("gesture"),
             "text": row["text"],
             "gesture": row["gesture"], "understood": outcome.get("understood"),
             "confidence": outcome.get("confidence"), "reward": outcome.get("reward"),
             "components": outcome.get("components"), "shown_at": row["shown_at"],
             "replied_at": row["replied_at"]}
        )  # fmt: skip
    for row in store.rows("answers"):
        game = games[row["game_id"]]
        found.append(
            {"kind": "answer", **whose(game), "item": row["item"], "value": row["value"],
             "shown_at": row["shown_at"], "answered_at": row["answered_at"]}
        )  # fmt: skip
    return found
