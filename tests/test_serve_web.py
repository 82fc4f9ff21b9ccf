"""The study's web server through Starlette's test client: the consent page, a participant's page and API, the
anti-forgery token, bounded and well-formed bodies, the secret of the export, the gestures' drawings."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
from starlette.testclient import TestClient

from hmarl.paths import ROOT
from hmarl.serve.conduct import Conductor
from hmarl.serve.pictograms import pose_of, poses_differ
from hmarl.serve.server import MAX_BODY, create_app
from hmarl.serve.store import Store
from hmarl.serve.studyfile import read_study

RUN = ROOT / "checkpoints" / "quiz_joint"
STUDY = f"""\
title: A <b>test</b> study
consent: |
  You agree.

  Second paragraph <script>alert(1)</script>.
conditions:
  learnt: {{run: {RUN}}}
  silent: {{run: {RUN}, gestures: verbal_only}}
questionnaire:
  points: 5
  source: own items
  items:
    - {{name: performance, text: "How well did it play?", low: badly, high: well}}
completion_code: DONE-1
"""
SECRET = "s3cret-for-the-test-of-32-characters-at-least"


@pytest.fixture
def client(tmp_path: Path) -> TestClient:
    path = tmp_path / "study.yaml"
    path.write_text(STUDY, encoding="utf-8")
    study = read_study(path)
    store = Store(f"sqlite:///{tmp_path / 'study.db'}", study)
    conductor = Conductor(study, store, online_root=tmp_path / "online")
    return TestClient(create_app(conductor, secret=SECRET), base_url="http://testserver")


def _csrf(client: TestClient) -> str:
    page = client.get("/")
    assert page.status_code == 200
    return page.cookies.get("hmarl_csrf") or client.cookies["hmarl_csrf"]


def _post(client: TestClient, url: str, body: Any, csrf: str) -> Any:
    return client.post(
        url, content=json.dumps(body), headers={"X-CSRF-Token": csrf, "Content-Type": "application/json"}
    )


def _stored(client: TestClient) -> dict[str, int]:
    export = client.get("/admin/export.jsonl", headers={"Authorization": f"Bearer {SECRET}"}).text
    kinds = [json.loads(line)["kind"] for line in export.splitlines()]
    return {kind: kinds.count(kind) for kind in ("game", "exchange", "answer")}


def test_the_consent_page_escapes_the_study_file_and_forbids_other_scripts(client: TestClient) -> None:
    page = client.get("/")
    assert page.status_code == 200
    assert "A &lt;b&gt;test&lt;/b&gt; study" in page.text and "<script>alert" not in page.text
    assert page.text.count("<p>") == 2  # one paragraph each
    policy = page.headers["content-security-policy"]
    assert "script-src 'self'" in policy and "frame-ancestors 'none'" in policy
    assert page.headers["referrer-policy"] == "no-referrer" and page.headers["cache-control"] == "no-store"
    assert (
        "samesite=strict" in page.headers["set-cookie"].lower()
        and "httponly" in page.headers["set-cookie"].lower()
    )


def test_a_participant_arrives_plays_and_answers_through_the_api(client: TestClient) -> None:
    csrf = _csrf(client)
    arrived = _post(client, "/api/arrive", {}, csrf)
    assert arrived.status_code == 200
    token = arrived.json()["token"]
    assert len(token) >= 24 and arrived.json()["url"] == f"/s/{token}"
    assert client.get(f"/s/{token}").status_code == 200
    view = client.get(f"/api/s/{token}/view").json()
    assert view["phase"] == "game" and view["shown"]["said"].startswith("Hi")
    view = _post(
        client, f"/api/s/{token}/reply", {"text": "My name is <script>x</script>", "gesture": "NodYes"}, csrf
    ).json()
    assert view["lines"][0]["text"] == "My name is <script>x</script>"  # data, set as text by the page
    assert view["lines"][0]["their_gesture"] == "NodYes"
    assert _stored(client)["exchange"] == 1


@pytest.mark.parametrize(
    ("body", "headers", "status"),
    [
        ({"text": "yes", "gesture": "Moonwalk"}, {}, 400),
        ({"text": "x" * 301, "gesture": ""}, {}, 400),
        ({"text": "yes", "gesture": "", "extra": 1}, {}, 400),
        ("not json at all", {"raw": "1"}, 400),
        ({"text": "y" * (MAX_BODY + 10), "gesture": ""}, {}, 413),
        ({"text": "yes", "gesture": ""}, {"Content-Type": "text/plain"}, 415),
        ({"text": "yes", "gesture": ""}, {"X-CSRF-Token": "forged"}, 403),
        ({"text": "yes", "gesture": ""}, {"Origin": "http://evil.example"}, 403),
    ],
)
def test_a_bad_request_gets_a_clear_4xx_and_stores_nothing(
    client: TestClient, body: Any, headers: dict[str, str], status: int
) -> None:
    csrf = _csrf(client)
    token = _post(client, "/api/arrive", {}, csrf).json()["token"]
    client.get(f"/api/s/{token}/view")
    before = _stored(client)
    raw = headers.pop("raw", None)
    sent = {"X-CSRF-Token": csrf, "Content-Type": "application/json", **headers}
    content = body if raw else json.dumps(body)
    response = client.post(f"/api/s/{token}/reply", content=content, headers=sent)
    assert response.status_code == status and response.json()["error"]
    assert _stored(client) == before


def test_a_forged_or_missing_token_and_a_wrong_secret_are_refused(client: TestClient) -> None:
    csrf = _csrf(client)
    assert client.get("/s/not-a-real-token-at-all-000").status_code == 403
    assert client.get("/api/s/not-a-real-token-at-all-000/view").status_code == 403
    assert (
        _post(
            client, "/api/s/not-a-real-token-at-all-000/reply", {"text": "y", "gesture": ""}, csrf
        ).status_code
        == 403
    )
    assert (
        client.post("/api/arrive", content="{}", headers={"Content-Type": "application/json"}).status_code
        == 403
    )
    assert client.get("/admin/export.jsonl").status_code == 401
    assert client.get("/admin/export.jsonl", headers={"Authorization": "Bearer wrong"}).status_code == 401


def test_the_export_is_pseudonymous_and_a_withdrawal_empties_it(client: TestClient) -> None:
    csrf = _csrf(client)
    token = _post(client, "/api/arrive", {}, csrf).json()["token"]
    client.get(f"/api/s/{token}/view")
    _post(client, f"/api/s/{token}/reply", {"text": "My name is Ana", "gesture": ""}, csrf)
    export = client.get("/admin/export.jsonl", headers={"Authorization": f"Bearer {SECRET}"}).text
    assert token not in export and "participant" in export and "My name is Ana" in export
    assert _post(client, f"/api/s/{token}/withdraw", {}, csrf).json() == {
        "phase": "withdrawn",
        "return_code": None,
    }
    assert client.get("/admin/export.jsonl", headers={"Authorization": f"Bearer {SECRET}"}).text == ""
    assert client.get(f"/api/s/{token}/view").status_code == 403


def test_every_gesture_has_a_drawing_of_its_own(client: TestClient) -> None:
    from hmarl.domain.loader import load_domain

    for domain in ("quiz", "museum_guide"):
        names = [g.name for g in load_domain(ROOT / "configs" / "domains" / f"{domain}.yaml").nonverbal]
        assert poses_differ(names), domain
    for name in [g.name for g in load_domain(ROOT / "configs" / "domains" / "quiz.yaml").nonverbal]:
        response = client.get(f"/gestures/{name}.svg")
        assert response.status_code == 200 and response.headers["content-type"].startswith("image/svg+xml")
        assert ET.fromstring(response.text).tag.endswith("svg")
    assert client.get("/gestures/Moonwalk.svg").status_code == 404
    assert pose_of("Moonwalk").mark == "M"


def test_a_domains_own_drawing_is_served_in_place_of_the_generated_one(tmp_path: Path) -> None:
    from hmarl.serve.pictograms import drawing

    own = tmp_path / "quiz.gestures"
    own.mkdir()
    (own / "Hello.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg"><title>mine</title></svg>', encoding="utf-8"
    )
    assert "mine" in drawing("Hello", own=own) and "mine" not in drawing("Bye", own=own)


def test_behind_a_tls_proxy_the_cookie_is_secure(client: TestClient) -> None:
    page = client.get("/", headers={"X-Forwarded-Proto": "https"})
    secure = TestClient(client.app, base_url="https://testserver").get("/")
    assert (
        "secure" in secure.headers["set-cookie"].lower()
        and "secure" not in page.headers["set-cookie"].lower()
    )


def test_a_study_of_another_dialogue_domain_is_played_and_drawn(tmp_path: Path) -> None:
    """The museum guide, a domain of its own with its generic simulator: trained briefly, then served."""
    from hmarl.cli import main

    run = tmp_path / "museum"
    assert (
        main(
            [
                "train",
                str(ROOT / "configs" / "experiments" / "museum_guide_joint_tabular.yaml"),
                "--out",
                str(run),
                "--set",
                "train.episodes=30",
            ]
        )
        == 0
    )
    path = tmp_path / "study.yaml"
    path.write_text(STUDY.replace(str(RUN), str(run)), encoding="utf-8")
    study = read_study(path)
    conductor = Conductor(
        study, Store(f"sqlite:///{tmp_path / 'study.db'}", study), online_root=tmp_path / "o"
    )
    web = TestClient(create_app(conductor, secret=SECRET))
    csrf = _csrf(web)
    token = _post(web, "/api/arrive", {}, csrf).json()["token"]
    view = web.get(f"/api/s/{token}/view").json()
    names = [g["name"] for g in view["gestures"]]
    assert view["phase"] == "game" and view["shown"]["said"] and "Wave" in names
    assert "quiz" not in json.dumps(view).lower()
    view = _post(web, f"/api/s/{token}/reply", {"text": "yes", "gesture": "Wave"}, csrf).json()
    assert view["lines"][0]["their_gesture"] == "Wave"
    for name in names:
        assert web.get(f"/gestures/{name}.svg").status_code == 200


@pytest.mark.parametrize("command", ["serve", "results"])
def test_without_the_web_extra_the_command_names_what_to_install(tmp_path: Path, command: str) -> None:
    """The web dependencies are imported only when the command runs; missing, they are named with the install
    line (simulated by making starlette and sqlalchemy unimportable in a fresh interpreter; SciPy is core)."""
    import subprocess
    import sys

    path = tmp_path / "study.yaml"
    path.write_text(STUDY, encoding="utf-8")
    code = (
        "import sys\nsys.modules['starlette'] = None\nsys.modules['sqlalchemy'] = None\n"
        f"from hmarl.cli import main\nsys.exit(main([{command!r}, {str(path)!r}]))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.returncode == 2, done.stderr
    assert "pip install -e '.[web]'" in done.stderr and "Traceback" not in done.stderr
