"""`hmarl serve STUDY.yaml`: the study's web server, Starlette on uvicorn (the `web` extra).

Pages: `/` is the consent page (with `arrival: link`, `/?PARAM=ID`); agreeing mints the participant's token
and opens `/s/TOKEN`, their own page, which plays the games and asks the questionnaires through a small JSON
API (`/api/s/TOKEN/view`, `reply`, `answer`, `withdraw`). `/gestures/NAME.svg` draws each gesture, `/assets/`
holds the page's script and style (shipped in the wheel), and `/admin/export.jsonl` the data, for the bearer
of the secret given at start-up.

Every answer of the API is the participant's view after the request (`hmarl.serve.conduct`); a request that is
refused gets a 4xx with `{"error": ...}` and stores nothing. A POST must carry the page's anti-forgery token
(`X-CSRF-Token`, equal to the `hmarl_csrf` cookie, which is SameSite=Strict) and a JSON body of at most
`MAX_BODY` bytes. Every page forbids scripts but its own (a Content-Security-Policy), sends no referrer (the
token is in the address) and is never cached.
"""

from __future__ import annotations

import hmac
import html
import json
import re
import secrets
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from hmarl.serve.conduct import Conductor, Refused
from hmarl.serve.pictograms import drawing

ASSETS = Path(__file__).with_name("assets")
MAX_BODY = 16 * 1024
"""The largest request body accepted (bytes): a reply is at most 300 characters."""
CSRF = "hmarl_csrf"
HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
    "connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
    "X-Frame-Options": "DENY",
}


def create_app(conductor: Conductor, *, secret: str, pictograms: Path | None = None) -> Starlette:
    """The web application over `conductor`; `secret` opens `/admin/`; `pictograms` is the domain's own
    directory of gesture drawings, if it has one."""
    study = conductor.study
    descriptions = {g.name: g.description for g in next(iter(conductor.robots.values())).domain.nonverbal}

    def page(request: Request, body: str, *, token: str = "") -> HTMLResponse:
        csrf = csrf_of(request)
        title = html.escape(study.title)
        meta = (
            f'<meta name="hmarl-csrf" content="{csrf}"><meta name="hmarl-token" '
            f'content="{html.escape(token)}">'
            f'<meta name="hmarl-speech" content="{"on" if study.speech else "off"}">'
        )
        text = (
            f'<!doctype html><html lang="en"><head><meta charset="utf-8"><meta name="viewport" '
            f'content="width=device-width, initial-scale=1">{meta}<title>{title}</title><link '
            f'rel="stylesheet" href="/assets/style.css"></head><body><header><h1>{title}</h1></header><main '
            f'id="main">{body}</main><script src="/assets/app.js"></script></body></html>'
        )
        response = HTMLResponse(text, headers=HEADERS)
        secure = request.url.scheme == "https"  # behind a TLS proxy that says so (docs/user-study.md)
        response.set_cookie(CSRF, csrf, httponly=True, samesite="strict", path="/", secure=secure)
        return response

    def csrf_of(request: Request) -> str:
        """The page's anti-forgery token: the cookie's, if it is one this server made, else a new one."""
        found = request.cookies.get(CSRF, "")
        return found if re.fullmatch(r"[A-Za-z0-9_-]{43}", found) else secrets.token_urlsafe(32)

    async def consent(request: Request) -> Response:
        external = ""
        if study.arrival == "link":
            external = request.query_params.get(study.link_parameter, "")
            if not external or len(external) > 128 or not external.isprintable():
                return _error_page(
                    400, f"This study is reached through its link (with {study.link_parameter})."
                )
        paragraphs = "".join(
            f"<p>{html.escape(p.strip())}</p>" for p in study.consent.split("\n\n") if p.strip()
        )
        body = (
            f'<section class="card consent"><h2>Before you start</h2>{paragraphs}'
            f'<button id="agree" class="primary" data-external="{html.escape(external)}">I agree, '
            f"start</button>"
            "</section>"
        )
        return page(request, body)

    async def participant_page(request: Request) -> Response:
        token = request.path_params["token"]
        try:
            await run_in_threadpool(conductor.view, token)
        except Refused as refused:
            return _error_page(refused.status, _why(refused))
        return page(request, '<p class="loading">Loading...</p>', token=token)

    async def arrive(request: Request) -> Response:
        body = await _json_body(request)
        if isinstance(body, Response):
            return body
        external = body.get("external_id") if isinstance(body, dict) else None
        if study.arrival == "link" and not external:
            return _refusal(
                Refused(400, f"external_id: this study takes the id from the link ({study.link_parameter})")
            )
        try:
            token = await run_in_threadpool(conductor.arrive, external if study.arrival == "link" else None)
        except Refused as refused:
            return _refusal(refused)
        return JSONResponse({"token": token, "url": f"/s/{token}"}, headers=HEADERS)

    def api(call: Any) -> Any:
        async def endpoint(request: Request) -> Response:
            token = request.path_params["token"]
            body: Any = {}
            if request.method == "POST":
                body = await _json_body(request)
                if isinstance(body, Response):
                    return body
            try:
                view = await run_in_threadpool(call, token, body)
            except Refused as refused:
                return _refusal(refused)
            return JSONResponse(view, headers=HEADERS)

        return endpoint

    def reply(token: str, body: Any) -> Any:
        if not isinstance(body, dict) or set(body) - {"text", "gesture"}:
            raise Refused(400, "expected {text, gesture}")
        return conductor.reply(token, body.get("text"), body.get("gesture", ""))

    def answer(token: str, body: Any) -> Any:
        if not isinstance(body, dict) or set(body) != {"answers"}:
            raise Refused(400, "expected {answers}")
        return conductor.answer(token, body["answers"])

    def withdraw(token: str, body: Any) -> Any:
        conductor.withdraw(token)
        return {"phase": "withdrawn"}

    async def gesture(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in descriptions:
            return PlainTextResponse("no such gesture", status_code=404, headers=HEADERS)
        svg = drawing(name, descriptions[name], own=pictograms)
        return Response(svg, media_type="image/svg+xml", headers={**HEADERS, "Cache-Control": "max-age=3600"})

    async def export(request: Request) -> Response:
        given = request.headers.get("authorization", "")
        if not hmac.compare_digest(given.encode(), f"Bearer {secret}".encode()):
            return JSONResponse(
                {"error": "the results need the secret given at start-up"}, status_code=401, headers=HEADERS
            )
        from hmarl.serve.export import records

        rows = await run_in_threadpool(records, conductor.store)
        text = "".join(json.dumps(row, ensure_ascii=False) + "\n" for row in rows)
        return Response(text, media_type="application/x-ndjson", headers=HEADERS)

    routes = [
        Route("/", consent),
        Route("/s/{token}", participant_page),
        Route("/api/arrive", arrive, methods=["POST"]),
        Route("/api/s/{token}/view", api(lambda token, body: conductor.view(token))),
        Route("/api/s/{token}/reply", api(reply), methods=["POST"]),
        Route("/api/s/{token}/answer", api(answer), methods=["POST"]),
        Route("/api/s/{token}/withdraw", api(withdraw), methods=["POST"]),
        Route("/gestures/{name}.svg", gesture),
        Route("/admin/export.jsonl", export),
        Mount("/assets", StaticFiles(directory=ASSETS)),
    ]

    @asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        yield
        # the online learners' checkpoints, on a clean stop (SIGTERM, Ctrl-C)
        await run_in_threadpool(conductor.stop)

    return Starlette(routes=routes, lifespan=lifespan)


async def _json_body(request: Request) -> Any:
    """The request's JSON body, or the 4xx response that refuses it: a forged request (no anti-forgery token
    equal to the cookie, or another origin), a body too large or not JSON."""
    cookie = request.cookies.get(CSRF, "")
    header = request.headers.get("x-csrf-token", "")
    if not cookie or not hmac.compare_digest(cookie.encode(), header.encode()):
        return _refusal(
            Refused(403, "this request did not come from the study's page (no anti-forgery token)")
        )
    origin = request.headers.get("origin")
    if origin is not None and origin.split("://", 1)[-1] != request.headers.get("host", ""):
        return _refusal(Refused(403, "this request came from another site"))
    if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
        return _refusal(Refused(415, "expected a JSON body (Content-Type: application/json)"))
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > MAX_BODY):
        return _refusal(Refused(413, f"the body is larger than {MAX_BODY} bytes"))
    data = b""
    async for chunk in request.stream():
        data += chunk
        if len(data) > MAX_BODY:
            return _refusal(Refused(413, f"the body is larger than {MAX_BODY} bytes"))
    try:
        return json.loads(data.decode("utf-8")) if data else {}
    except (UnicodeDecodeError, json.JSONDecodeError):
        return _refusal(Refused(400, "the body is not JSON"))


def _refusal(refused: Refused) -> JSONResponse:
    return JSONResponse({"error": refused.message}, status_code=refused.status, headers=HEADERS)


def _why(refused: Refused) -> str:
    if refused.status == 410:
        return "This session has expired. Thank you for your time."
    return "There is no such session: it may have been withdrawn, or the link is not complete."


def _error_page(status: int, message: str) -> HTMLResponse:
    text = (
        '<!doctype html><html lang="en"><head><meta charset="utf-8"><title>Not available</title>'
        f'<link rel="stylesheet" href="/assets/style.css"></head><body><main><section class="card">'
        f"<p>{html.escape(message)}</p></section></main></body></html>"
    )
    return HTMLResponse(text, status_code=status, headers=HEADERS)
