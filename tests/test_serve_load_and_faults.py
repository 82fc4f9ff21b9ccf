"""`hmarl serve` under load and under faults, as a user runs it.

- Load: 50 participants at once (a thread each), each arriving and sending 8 replies of their own, 0.5 to 1.5
  s apart (a person takes longer to read and type); no exchange is lost, none lands in another's session. The
  reply times are printed, never asserted (the machines are shared).
- Faults: the server is SIGKILLed mid-game, twice, and restarted; the participants continue where they were,
  and the online learner, after a clean stop, equals that of a server never killed that was sent the same
  replies in the same order, entry for entry.
"""

from __future__ import annotations

import os
import random
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hmarl.runs import checkpoints
from tests.serving import REPLIES, RUN, Participant, Server, study_text

PARTICIPANTS, REPLIES_EACH = 50, 8


@pytest.mark.slow
def test_fifty_participants_at_once_lose_nothing_and_see_only_their_own(tmp_path: Path) -> None:
    (tmp_path / "study.yaml").write_text(study_text(f"  learnt: {{run: {RUN}}}\n"), encoding="utf-8")
    server = Server(tmp_path).start()
    try:
        people = [Participant(server.url) for _ in range(PARTICIPANTS)]
        failures: list[str] = []

        def play(i: int, person: Participant) -> None:
            pauses = random.Random(i)
            try:
                person.arrive()
                for k in range(REPLIES_EACH):
                    time.sleep(pauses.uniform(0.5, 1.5))
                    view = person.reply(f"participant {i} reply {k}")
                    assert view["lines"][-1]["text"] == f"participant {i} reply {k}", view["lines"][-1]
            except Exception as error:  # reported below, with the participant
                failures.append(f"{i}: {error!r}")

        threads = [threading.Thread(target=play, args=(i, p)) for i, p in enumerate(people)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=600)
        assert not failures, failures[:3]
        records = server.export()
    finally:
        server.stop()
    sent: dict[int, list[str]] = {}
    for r in records:
        if r["kind"] == "exchange":
            sent.setdefault(int(r["text"].split()[1]), []).append(r["text"])
    assert sent == {
        i: [f"participant {i} reply {k}" for k in range(REPLIES_EACH)] for i in range(PARTICIPANTS)
    }
    times = np.array([t for p in people for t in p.times[2:]])  # the replies, not the arrival and first view
    print(
        f"\n{len(times)} requests of {PARTICIPANTS} participants at once: median "
        f"{np.median(times) * 1e3:.0f} ms, 95th percentile {np.percentile(times, 95) * 1e3:.0f} ms"
    )


def _online_study(home: Path) -> None:
    home.mkdir()
    conditions = f"  online: {{run: {RUN}, online: true}}\n  learnt: {{run: {RUN}}}\n"
    (home / "study.yaml").write_text(study_text(conditions, "order: fixed\n"), encoding="utf-8")


def test_a_server_killed_mid_game_continues_and_its_online_learner_equals_one_never_killed(
    tmp_path: Path,
) -> None:
    _online_study(tmp_path / "killed")
    _online_study(tmp_path / "whole")
    killed, whole = Server(tmp_path / "killed").start(), Server(tmp_path / "whole").start()
    try:
        pairs = [(Participant(killed.url), Participant(whole.url)) for _ in range(2)]
        for a, b in pairs:
            assert a.arrive()["phase"] == b.arrive()["phase"] == "game"
        sent = 0
        for round_ in range(3):
            for a, b in pairs:
                for _ in range(5):
                    if a.view()["phase"] != "game":  # its online game is over: the rest is another condition
                        break
                    text = REPLIES[sent % len(REPLIES)]
                    va, vb = a.reply(text), b.reply(text)
                    assert va == vb  # the same game, the same robot
                    sent += 1
            if round_ < 2:  # SIGKILLed mid-game, restarted on the same port and database
                before = [a.view() for a, _ in pairs]
                killed.kill()
                killed.start()
                for (a, _), seen in zip(pairs, before, strict=True):
                    a.opener.open(f"{killed.url}/s/{a.token}", timeout=60).close()
                    assert a.view() == seen  # where they were
    finally:
        killed.stop()
        whole.stop()
    runs = [
        home / "runs" / "study-serve" / "online" / "online"
        for home in (tmp_path / "killed", tmp_path / "whole")
    ]
    found = [checkpoints.read(checkpoints.latest(run)) for run in runs]  # type: ignore[arg-type]
    assert (
        found[0]["learner"] == found[1]["learner"] and found[0]["last_exchange"] == found[1]["last_exchange"]
    )
    assert found[0]["episode"] == found[1]["episode"] == sent  # every reply learnt from, once


def test_a_second_server_on_the_same_database_exits_2_naming_the_first(tmp_path: Path) -> None:
    import subprocess
    import sys

    (tmp_path / "study.yaml").write_text(study_text(f"  learnt: {{run: {RUN}}}\n"), encoding="utf-8")
    first = Server(tmp_path).start()
    try:
        assert first.process is not None
        second = subprocess.run(
            [sys.executable, "-m", "hmarl", "serve", "study.yaml", "--port", str(first.port + 1)],
            cwd=tmp_path, env={**os.environ, "HMARL_SECRET": "s" * 40}, capture_output=True, text=True,
            timeout=120,
        )  # fmt: skip
        assert second.returncode == 2
        assert f"pid {first.process.pid}" in second.stderr and len(second.stderr.strip().splitlines()) == 1
        assert "Traceback" not in second.stderr
    finally:
        first.stop()


@pytest.mark.parametrize(("secret", "said"), [("a", "has 1 characters"), ("", "has 0 characters")])
def test_a_weak_secret_is_one_line_and_exit_2(tmp_path: Path, secret: str, said: str) -> None:
    import subprocess
    import sys

    (tmp_path / "study.yaml").write_text(study_text(f"  learnt: {{run: {RUN}}}\n"), encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "hmarl", "serve", "study.yaml"], cwd=tmp_path,
        env={**os.environ, "HMARL_SECRET": secret}, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2 and "HMARL_SECRET" in done.stderr and said in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_a_default_path_that_cannot_be_made_is_one_line_and_exit_2(tmp_path: Path) -> None:
    """runs/ is a file here, as a read-only working directory would refuse it too (root writes anywhere)."""
    import subprocess
    import sys

    (tmp_path / "study.yaml").write_text(study_text(f"  learnt: {{run: {RUN}}}\n"), encoding="utf-8")
    (tmp_path / "runs").write_text("a file in the way")
    done = subprocess.run(
        [sys.executable, "-m", "hmarl", "serve", "study.yaml"], cwd=tmp_path,
        env={**os.environ, "HMARL_SECRET": "s" * 40}, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2 and "--db" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert "Traceback" not in done.stderr
