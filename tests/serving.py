"""What the tests of `hmarl serve` share: a study file, a server started as a user starts it, and a
participant who talks to it over HTTP as the page does (a cookie jar, the anti-forgery header, JSON)."""

from __future__ import annotations

import http.cookiejar
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hmarl.paths import ROOT

RUN = ROOT / "checkpoints" / "quiz_joint"
SECRET = "serve-test-secret-of-32-characters-or-more"
REPLIES = [
    "My name is Ana",
    "yes",
    "you ask me",
    "ok",
    "2",
    "I don't know",
    "blorp",
    "yes",
    "1",
    "ok",
    "I want to ask you",
    "What is the capital of Italy: Rome, Milan or Turin?",
    "correct",
    "ok",
    "stop",
    "yes",
    "bye",
]
QUESTIONNAIRE = """\
questionnaire:
  points: 5
  source: own items
  items:
    - {name: performance, text: "How well did the robot play this game?", low: very badly, high: very well}
  attention:
    - {name: check, text: "To show that you read this, choose the middle point.", low: first, high: last,
       expect: 3}
"""


def study_text(conditions: str, extra: str = "") -> str:
    return (
        "title: Play a quiz with a robot\nconsent: |\n  You will play short quiz games with a robot.\n\n"
        "  Nothing that identifies you is stored.\n"
        f"conditions:\n{conditions}{QUESTIONNAIRE}completion_code: SERVE-OK\n{extra}"
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Server:
    """`hmarl serve study.yaml` in `home`, as a user starts it."""

    home: Path
    port: int = field(default_factory=free_port)
    process: subprocess.Popen[str] | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> Server:
        env = {**os.environ, "HMARL_SECRET": SECRET}
        self.process = subprocess.Popen(
            [sys.executable, "-m", "hmarl", "serve", "study.yaml", "--port", str(self.port)],
            cwd=self.home,
            env=env,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(600):
            try:
                urllib.request.urlopen(self.url, timeout=1).close()
                return self
            except OSError:
                if self.process.poll() is not None:
                    raise RuntimeError(
                        self.process.stderr.read() if self.process.stderr else "it stopped"
                    ) from None
                time.sleep(0.1)
        raise RuntimeError("the server did not answer in 60 s")

    def kill(self) -> None:
        """SIGKILL: no chance to checkpoint or close anything."""
        assert self.process is not None
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=30)

    def stop(self) -> None:
        """SIGTERM: a clean stop."""
        assert self.process is not None
        self.process.terminate()
        self.process.wait(timeout=60)

    def export(self) -> list[dict[str, Any]]:
        request = urllib.request.Request(
            f"{self.url}/admin/export.jsonl", headers={"Authorization": f"Bearer {SECRET}"}
        )
        with urllib.request.urlopen(request, timeout=30) as response:
            return [json.loads(line) for line in response.read().decode("utf-8").splitlines()]


class Participant:
    """A participant's browser, as far as the server sees it: cookies, the page's anti-forgery token, JSON."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.jar = http.cookiejar.CookieJar()
        self.opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(self.jar))
        self.token = ""
        self.times: list[float] = []

    def _csrf(self) -> str:
        return next(str(c.value) for c in self.jar if c.name == "hmarl_csrf")

    def call(self, path: str, body: Any = None) -> tuple[int, Any]:
        data = None if body is None else json.dumps(body).encode("utf-8")
        headers = {} if body is None else {"Content-Type": "application/json", "X-CSRF-Token": self._csrf()}
        request = urllib.request.Request(f"{self.url}{path}", data=data, headers=headers)
        began = time.perf_counter()
        try:
            with self.opener.open(request, timeout=60) as response:
                status, raw = response.status, response.read()
        except urllib.error.HTTPError as error:
            status, raw = error.code, error.read()
        self.times.append(time.perf_counter() - began)
        return status, json.loads(raw) if raw[:1] in (b"{", b"[") else raw.decode("utf-8")

    def arrive(self) -> dict[str, Any]:
        self.opener.open(f"{self.url}/", timeout=60).close()  # the consent page sets the cookie
        status, arrived = self.call("/api/arrive", {})
        assert status == 200, arrived
        self.token = arrived["token"]
        return self.view()

    def view(self) -> dict[str, Any]:
        status, view = self.call(f"/api/s/{self.token}/view")
        assert status == 200, view
        return dict(view)

    def reply(self, text: str, gesture: str = "") -> dict[str, Any]:
        status, view = self.call(f"/api/s/{self.token}/reply", {"text": text, "gesture": gesture})
        assert status == 200, view
        return dict(view)
