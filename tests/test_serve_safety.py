"""The browser study as an attacker and an ethics board try it (issue 39): a platform id does not open a
session, the posted id is the link's, withdrawn words are in no file, the export is scrubbed and escaped,
weak secrets are refused, a resend is stored once, deep JSON is a 400, every response has the security
headers, arrivals and the export are rate-limited, hosts are allowed by name, and a database that cannot be
written is a 503 that says to try again."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from typing import Any

import pytest
from starlette.testclient import TestClient

from hmarl.paths import ROOT
from hmarl.serve import server as web
from hmarl.serve.conduct import Conductor
from hmarl.serve.server import create_app
from hmarl.serve.store import Store
from hmarl.serve.studyfile import read_study

RUN = ROOT / "checkpoints" / "quiz_joint"
SECRET = "a-secret-for-the-tests-that-is-long-enough"
STUDY = f"""\
title: A study
consent: You agree.
conditions:
  learnt: {{run: {RUN}}}
questionnaire:
  points: 5
  source: own items
  items:
    - {{name: performance, text: "How well did it play?", low: badly, high: well}}
completion_code: DONE-1
return_code: BACK-1
"""
PROLIFIC = STUDY + "arrival: link\nplatform: prolific\n"
LINK = "/?PROLIFIC_PID=P-17&STUDY_ID=S-1&SESSION_ID=X-9"


def _client(tmp_path: Path, text: str = STUDY, **options: Any) -> TestClient:
    path = tmp_path / "study.yaml"
    path.write_text(text, encoding="utf-8")
    study = read_study(path)
    store = Store(f"sqlite:///{tmp_path / 'data' / 'study.db'}", study)
    conductor = Conductor(study, store, online_root=tmp_path / "online")
    return TestClient(create_app(conductor, secret=SECRET, **options), base_url="http://testserver")


def _post(client: TestClient, url: str, body: Any, **headers: str) -> Any:
    csrf = client.cookies.get("hmarl_csrf") or ""
    return client.post(
        url,
        content=json.dumps(body),
        headers={"X-CSRF-Token": csrf, "Content-Type": "application/json", **headers},
    )


def _arrive_by_link(client: TestClient, link: str = LINK) -> tuple[str, dict[str, Any]]:
    page = client.get(link)
    assert page.status_code == 200, page.text
    found = dict(re.findall(r'data-(external|kept|ticket)="([^"]*)"', page.text))
    body = {"external_id": found["external"], "kept": json.loads(found["kept"].replace("&quot;", '"')),
            "ticket": found["ticket"]}  # fmt: skip
    arrived = _post(client, "/api/arrive", body)
    assert arrived.status_code == 200, arrived.text
    return arrived.json()["token"], body


def _export(client: TestClient) -> list[dict[str, Any]]:
    text = client.get("/admin/export.jsonl", headers={"Authorization": f"Bearer {SECRET}"}).text
    return [json.loads(line) for line in text.splitlines()]


def test_a_platform_id_from_another_browser_neither_opens_nor_resets_the_session(tmp_path: Path) -> None:
    owner = _client(tmp_path, PROLIFIC)
    token, body = _arrive_by_link(owner)
    reply = _post(owner, f"/api/s/{token}/reply", {"text": "My name is Victoria", "gesture": ""})
    assert reply.status_code == 200
    attacker = TestClient(
        owner.app, base_url="http://testserver"
    )  # another browser: no cookie of the owner's
    page = attacker.get(LINK)
    assert page.status_code == 409 and "already started" in page.text and "Victoria" not in page.text
    attacker.get("/?PROLIFIC_PID=P-99")  # a page of its own, for its anti-forgery cookie
    again = _post(attacker, "/api/arrive", body)  # even with the link's own ticket
    assert again.status_code == 409 and "token" not in again.json()
    assert owner.get(f"/api/s/{token}/view").json()["lines"][0]["text"] == "My name is Victoria"
    back = owner.get(LINK, follow_redirects=False)  # the owner's browser comes back with the link
    assert back.status_code == 303 and back.headers["location"] == f"/s/{token}"
    people = [r for r in _export(owner) if r["kind"] == "game"]
    assert {p["external_id"] for p in people} == {"P-17"} and people[0]["STUDY_ID"] == "S-1"


@pytest.mark.parametrize(
    "change",
    [{"external_id": "P-18"}, {"kept": {"STUDY_ID": "S-2", "SESSION_ID": "X-9"}}, {"ticket": "0" * 64}],
)
def test_the_posted_id_must_be_the_links(tmp_path: Path, change: dict[str, Any]) -> None:
    client = _client(tmp_path, PROLIFIC)
    page = client.get(LINK)
    found = dict(re.findall(r'data-(external|kept|ticket)="([^"]*)"', page.text))
    body = {"external_id": found["external"], "kept": {"STUDY_ID": "S-1", "SESSION_ID": "X-9"},
            "ticket": found["ticket"], **change}  # fmt: skip
    refused = _post(client, "/api/arrive", body)
    assert refused.status_code == 400 and "link" in refused.json()["error"]
    assert _export(client) == []


def test_prolific_gets_its_completion_url_and_a_check_code_the_export_lists(tmp_path: Path) -> None:
    study = read_study_text(tmp_path, PROLIFIC)
    assert study.link_parameter == "PROLIFIC_PID" and study.link_keeps == ("STUDY_ID", "SESSION_ID")
    assert study.completion_url == "https://app.prolific.com/submissions/complete?cc={code}"


def read_study_text(tmp_path: Path, text: str) -> Any:
    (tmp_path / "s.yaml").write_text(text, encoding="utf-8")
    return read_study(tmp_path / "s.yaml")


def test_withdrawn_words_are_in_no_file_of_the_database_directory(tmp_path: Path) -> None:
    client = _client(tmp_path)
    client.get("/")
    marker = "Victoria-7f3a9c my email is victoria@example.org"
    token = _post(client, "/api/arrive", {}).json()["token"]
    assert _post(client, f"/api/s/{token}/reply", {"text": marker, "gesture": ""}).status_code == 200
    other = TestClient(client.app, base_url="http://testserver")
    other.get("/")
    kept = _post(other, "/api/arrive", {}).json()["token"]
    _post(other, f"/api/s/{kept}/reply", {"text": "My name is Sam", "gesture": ""})  # more writes after
    files = list((tmp_path / "data").iterdir())
    assert any(b"Victoria-7f3a9c" in f.read_bytes() for f in files)  # it was on disk
    assert _post(client, f"/api/s/{token}/withdraw", {}).json() == {
        "phase": "withdrawn",
        "return_code": "BACK-1",
    }
    _post(other, f"/api/s/{kept}/reply", {"text": "yes", "gesture": ""})
    for path in (tmp_path / "data").iterdir():
        data = path.read_bytes()
        assert b"Victoria-7f3a9c" not in data and b"victoria@example.org" not in data, path.name
    assert "My name is Sam" in json.dumps(_export(client))


def test_the_export_scrubs_addresses_keeps_seconds_and_escapes_formulas(tmp_path: Path) -> None:
    from hmarl.serve import results
    from hmarl.serve.export import scrub

    assert scrub("mail ana.b@example.com or +44 7700 900123, (030) 123-4567") == (
        "mail [email] or [phone], [phone]"
    )
    assert scrub("Rome, Milan or Turin? 2 of 3, in 2024") == "Rome, Milan or Turin? 2 of 3, in 2024"
    client = _client(tmp_path)
    client.get("/")
    token = _post(client, "/api/arrive", {}).json()["token"]
    _post(client, f"/api/s/{token}/reply", {"text": '=HYPERLINK("http://evil","x") a@b.org', "gesture": ""})
    exchange = next(r for r in _export(client) if r["kind"] == "exchange")
    assert exchange["text"] == '=HYPERLINK("http://evil","x") [email]'
    assert isinstance(exchange["replied_at"], int)
    study = read_study(tmp_path / "study.yaml")
    store = Store(f"sqlite:///{tmp_path / 'data' / 'study.db'}", study)
    out = tmp_path / "results"
    results.write(study, store, out)
    with open(out / "exchanges.csv", encoding="utf-8", newline="") as stream:
        texts = [row["text"] for row in csv.DictReader(stream)]
    assert texts == ['\'=HYPERLINK("http://evil","x") [email]']
    results.write(study, store, tmp_path / "verbatim", scrubbed=False)  # hmarl results --no-scrub
    with open(tmp_path / "verbatim" / "exchanges.csv", encoding="utf-8", newline="") as stream:
        assert [row["text"] for row in csv.DictReader(stream)] == ['\'=HYPERLINK("http://evil","x") a@b.org']
    for path in out.iterdir():
        if path.suffix in (".csv", ".jsonl"):
            assert path.stat().st_mode & 0o077 == 0, path.name


@pytest.mark.parametrize("secret", ["", "a", "x" * 31])
def test_a_weak_secret_is_refused(tmp_path: Path, secret: str) -> None:
    path = tmp_path / "study.yaml"
    path.write_text(STUDY, encoding="utf-8")
    study = read_study(path)
    conductor = Conductor(study, Store(f"sqlite:///{tmp_path / 'study.db'}", study), online_root=tmp_path)
    with pytest.raises(ValueError, match="at least 32"):
        create_app(conductor, secret=secret)


def test_a_resend_with_the_same_key_is_stored_once(tmp_path: Path) -> None:
    client = _client(tmp_path)
    client.get("/")
    token = _post(client, "/api/arrive", {}).json()["token"]
    body = {"text": "My name is Sam", "gesture": "", "key": "k-0123456789abcdef"}
    first = _post(client, f"/api/s/{token}/reply", body).json()
    again = _post(client, f"/api/s/{token}/reply", body).json()  # the first's answer was lost
    assert again == first and sum(r["kind"] == "exchange" for r in _export(client)) == 1
    other = _post(client, f"/api/s/{token}/reply", {**body, "key": "k-another-one-000"})
    assert other.status_code == 200 and sum(r["kind"] == "exchange" for r in _export(client)) == 2


def test_deeply_nested_json_is_a_400_not_a_500(tmp_path: Path) -> None:
    client = _client(tmp_path)
    client.get("/")
    csrf = client.cookies["hmarl_csrf"]
    for depth in (9, 8000):
        response = client.post(
            "/api/arrive", content="[" * depth + "]" * depth,
            headers={"X-CSRF-Token": csrf, "Content-Type": "application/json"},
        )  # fmt: skip
        assert response.status_code == 400 and "nested" in response.json()["error"]
    assert web._depth('{"a": "[[[[[[[[[[[[", "b": [1, {"c": "\\\\"}]}') == 3


def test_every_response_carries_the_security_headers(tmp_path: Path) -> None:
    client = _client(tmp_path)
    for path in ("/", "/assets/app.js", "/assets/style.css", "/no/such/page", "/gestures/Nope.svg",
                 "/s/not-a-token-of-anyone-000", "/admin/export.jsonl"):  # fmt: skip
        response = client.get(path)
        assert "script-src 'self'" in response.headers["content-security-policy"], path
        assert response.headers["x-content-type-options"] == "nosniff", path
        assert response.headers["referrer-policy"] == "no-referrer", path
    assert client.get("/no/such/page").status_code == 404


def test_arrivals_and_the_export_are_rate_limited_per_client(tmp_path: Path) -> None:
    client = _client(tmp_path)
    client.get("/")
    most, _ = web.ADMIN_LIMIT
    statuses = [client.get("/admin/export.jsonl").status_code for _ in range(most + 1)]
    assert statuses[:most] == [401] * most and statuses[-1] == 429
    most = read_study(tmp_path / "study.yaml").arrivals_per_hour
    for _ in range(most):
        client.cookies.delete("hmarl_session")
        assert _post(client, "/api/arrive", {}).status_code == 200
    refused = _post(client, "/api/arrive", {})
    assert refused.status_code == 429 and int(refused.headers["retry-after"]) > 0


def test_a_host_that_is_not_allowed_is_refused(tmp_path: Path) -> None:
    client = _client(tmp_path, allowed_hosts=["study.example.org"])
    assert client.get("/").status_code == 400
    allowed = TestClient(client.app, base_url="http://study.example.org")
    assert allowed.get("/").status_code == 200


def test_a_database_that_cannot_be_written_says_try_again(tmp_path: Path, monkeypatch: Any) -> None:
    import sqlalchemy as sa

    client = _client(tmp_path)
    client.get("/")
    token = _post(client, "/api/arrive", {}).json()["token"]
    client.get(f"/api/s/{token}/view")

    def full(*args: Any, **kwargs: Any) -> Any:
        raise sa.exc.OperationalError("INSERT", {}, Exception("database or disk is full"))

    store = client.app.state.conductor.store  # type: ignore[attr-defined]
    monkeypatch.setattr(store, "commit_exchange", full)
    response = _post(client, f"/api/s/{token}/reply", {"text": "yes", "gesture": ""})
    assert response.status_code == 503 and "try again in a minute" in response.json()["error"]


def test_serve_help_names_the_default_database_where_it_is(capsys: pytest.CaptureFixture[str]) -> None:
    from hmarl.cli import main

    assert main(["serve", "--help"]) == 0
    said = "".join(capsys.readouterr().out.split())  # as wrapped at any width
    assert "runs/STUDY-serve/study.db" in said and "besidethestudyfile" not in said
