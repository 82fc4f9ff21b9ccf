"""The order in which a participant meets the conditions, and each game's seed.

Participants are numbered in the order they arrive (0, 1, ...). With `counterbalanced` order and one game per
condition, participant k plays row k of a balanced Latin square (Williams' design): every condition is in
every position equally often, and follows every other condition equally often, over each n rows (2n for an odd
number of conditions n). When the games and the conditions differ in number, the order is a balanced random
one: the games are blocks of every condition once, each block in a random order of its own, and a last partial
block whose conditions rotate from participant to participant, so that over participants every condition is
played equally often (to one game). `fixed` plays the conditions in the file's order, over and over.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hmarl.seeding import fixed, fixed_sequence
from hmarl.serve.studyfile import Order


def williams(n: int) -> list[list[int]]:
    """The rows of a balanced Latin square over n conditions (0 .. n-1): n rows, 2n for odd n (each row then
    also reversed)."""
    if n < 1:
        raise ValueError(f"expected at least one condition, got {n}")
    first = [0 if j == 0 else (j + 1) // 2 if j % 2 else n - j // 2 for j in range(n)]
    rows = [[(value + r) % n for value in first] for r in range(n)]
    return rows + [row[::-1] for row in rows] if n % 2 else rows


def games_of(conditions: Sequence[str], games: int, order: Order, participant: int, seed: int) -> list[str]:
    """The conditions of participant `participant`'s `games` games, in the order played (see the module
    docstring); the same for the same arguments."""
    n = len(conditions)
    if n < 1 or games < 1 or participant < 0:
        raise ValueError(
            f"expected conditions, games >= 1 and a participant >= 0, got {n}, {games}, {participant}"
        )
    if order == "fixed":
        return [conditions[i % n] for i in range(games)]
    if games == n:
        rows = williams(n)
        return [conditions[i] for i in rows[participant % len(rows)]]
    rng = fixed("order", seed, participant)
    played: list[str] = []
    for _ in range(games // n):
        played += [conditions[i] for i in rng.permutation(n)]
    rest = games % n
    if rest:
        shared = fixed("order", seed).permutation(n)  # one rotation for every participant
        start = (participant * rest) % n
        chosen = [int(shared[(start + i) % n]) for i in range(rest)]
        played += [conditions[chosen[i]] for i in rng.permutation(rest)]
    return played


def game_seed(seed: int, participant: int, game: int) -> int:
    """The seed of a participant's game (its dialogue's recognition errors and questions): fixed by the
    study's seed, the participant's number and the game's, so that a game rebuilt from the store replays the
    same."""
    state = fixed_sequence("games", seed, participant, game).generate_state(1, dtype=np.uint32)
    return int(state[0]) & 0x7FFFFFFF
