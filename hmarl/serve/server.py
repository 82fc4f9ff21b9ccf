"""`hmarl serve STUDY.yaml`: the study's web server, Starlette on uvicorn (the `web` extra).

Pages: `/` is the consent page (with `arrival: link`, `/?PARAM=ID`); agreeing mints the participant's token
and opens `/s/TOKEN`, their own page, which plays the games and asks the questionnaires through a small JSON
API (`/api/s/TOKEN/view`, `reply`, `answer`, `withdraw`). `/gestures/NAME.svg` draws each gesture, `/assets/`
holds the page's script and style (shipped in the wheel), and `/admin/export.jsonl` the data, for the bearer
of the secret given at start-up.

Every answer of the API is the participant's view after the request (`hmarl.serve.conduct`); a request that is
refused gets a 4xx with `{"error": ...}` and stores nothing. A POST must carry the page's anti-forgery token
(`X-CSRF-Token`, equal to the `hmarl_csrf` cookie, which is SameSite=Strict) and a JSON body of at most
`MAX_BODY` bytes nested at most `MAX_DEPTH` deep. Every response, pages, assets and errors alike, forbids
scripts but the page's own (a Content-Security-Policy), sends no referrer (the token is in the address) and is
never cached (`HEADERS`, which `_Headers` sets on every response that has not set its own). Arrivals and the
export are rate-limited per client (`ADMIN_LIMIT`, the study's `arrivals_per_hour`); with `allowed_hosts`, a
request for another host is refused (Starlette's TrustedHostMiddleware).

Arriving: the token is also set as the `hmarl_session` cookie (HttpOnly, SameSite=Lax, so that it comes back
with a link from the recruiting platform). With `arrival: link`, the consent page carries a ticket, the HMAC
of the link's id and kept parameters under the secret, which the arrival must return with the same id: the
posted id is the link's. A known id opens its session again only for the browser that holds its cookie; any
other browser gets a page saying the study was already started (`Conductor.arrive`).

A database that cannot be written (a full disk, a read-only directory) gives the participant "try again in a
minute" (503) and the log a line; nothing else reaches a 500 with a traceback.
"""

from __future__ import annotations

import hashlib
import hmac
import html
import json
import re
import secrets
import sys
import threading
import time
from collections import deque
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, RedirectResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from hmarl.serve.conduct import Conductor, Refused
from hmarl.serve.pictograms import drawing

ASSETS = Path(__file__).with_name("assets")
MAX_BODY = 16 * 1024
"""The largest request body accepted (bytes): a reply is at most 300 characters."""
MAX_DEPTH = 8
"""The deepest nesting of a request's JSON body: the API's deepest is 2 (`{"answers": {...}}`)."""
MIN_SECRET = 32
"""The fewest characters of the export's secret."""
ADMIN_LIMIT = (10, 60.0)
"""The export's attempts per client (address) within a window of seconds; arrivals' is the study file's
`arrivals_per_hour`."""
CSRF = "hmarl_csrf"
SESSION = "hmarl_session"
HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
    "connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
    "X-Frame-Options": "DENY",
}


def create_app(
    conductor: Conductor,
    *,
    secret: str,
    pictograms: Path | None = None,
    allowed_hosts: list[str] | None = None,
    clock: Any = time.monotonic,
) -> Starlette:
    """The web application over `conductor`; `secret` (at least `MIN_SECRET` characters) opens `/admin/`;
    `pictograms` is the domain's own directory of gesture drawings, if it has one; `allowed_hosts` the host
    names it answers (None: any)."""
    if len(secret) < MIN_SECRET:
        raise ValueError(f"the export's secret has {len(secret)} characters: at least {MIN_SECRET}")
    study = conductor.study
    descriptions = {g.name: g.description for g in next(iter(conductor.robots.values())).domain.nonverbal}
    limiter = _Limiter(clock, {"arrive": (study.arrivals_per_hour, 3600.0), "admin": ADMIN_LIMIT})

    def ticket(external: str, kept: dict[str, str]) -> str:
        message = json.dumps([external, sorted(kept.items())]).encode()
        return hmac.new(secret.encode(), b"arrive\0" + message, hashlib.sha256).hexdigest()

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
        response = HTMLResponse(text)
        secure = request.url.scheme == "https"  # behind a TLS proxy that says so (docs/user-study.md)
        response.set_cookie(CSRF, csrf, httponly=True, samesite="strict", path="/", secure=secure)
        return response

    def csrf_of(request: Request) -> str:
        """The page's anti-forgery token: the cookie's, if it is one this server made, else a new one."""
        found = request.cookies.get(CSRF, "")
        return found if re.fullmatch(r"[A-Za-z0-9_-]{43}", found) else secrets.token_urlsafe(32)

    async def consent(request: Request) -> Response:
        external, kept = "", {}
        if study.arrival == "link":
            external = request.query_params.get(study.link_parameter, "")
            if not _printable(external):
                return _error_page(
                    400, f"This study is reached through its link (with {study.link_parameter})."
                )
            kept = {k: v for k in study.link_keeps if _printable(v := request.query_params.get(k, ""))}
        held = request.cookies.get(SESSION, "")
        resumed = await run_in_threadpool(_resumable, conductor, held, external or None)
        if resumed == "theirs":
            return RedirectResponse(f"/s/{held}", status_code=303)
        if resumed == "taken":
            return _error_page(409, ALREADY_STARTED)
        paragraphs = "".join(
            f"<p>{html.escape(p.strip())}</p>" for p in study.consent.split("\n\n") if p.strip()
        )
        arrival = (
            f' data-external="{html.escape(external)}" data-kept="{html.escape(json.dumps(kept))}" '
            f'data-ticket="{ticket(external, kept)}"'
            if external
            else ""
        )
        body = (
            f'<section class="card consent"><h2>Before you start</h2>{paragraphs}'
            f'<button id="agree" class="primary"{arrival}>I agree, start</button></section>'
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
        refused = limiter.refuse("arrive", request)
        if refused is not None:
            return refused
        body = await _json_body(request)
        if isinstance(body, Response):
            return body
        if not isinstance(body, dict):
            return _refusal(Refused(400, "expected an object"))
        external, kept = None, None
        if study.arrival == "link":
            external, kept, given = body.get("external_id"), body.get("kept", {}), body.get("ticket")
            if not isinstance(external, str) or not external:
                return _refusal(
                    Refused(
                        400, f"external_id: this study takes the id from the link ({study.link_parameter})"
                    )
                )
            if (
                not isinstance(kept, dict)
                or not all(isinstance(k, str) and isinstance(v, str) for k, v in kept.items())
                or not isinstance(given, str)
                or not hmac.compare_digest(given.encode(), ticket(external, kept).encode())
            ):
                return _refusal(Refused(400, "external_id: not the id of the link this page was opened with"))
        try:
            token = await run_in_threadpool(
                lambda: conductor.arrive(external, platform=kept, holding=request.cookies.get(SESSION))
            )
        except Refused as refused_now:
            return _refusal(refused_now)
        response = JSONResponse({"token": token, "url": f"/s/{token}"})
        age = int((study.idle_minutes + study.grace_minutes) * 60)
        response.set_cookie(SESSION, token, max_age=age, httponly=True, samesite="lax", path="/",
                            secure=request.url.scheme == "https")  # fmt: skip
        return response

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
            return JSONResponse(view)

        return endpoint

    def reply(token: str, body: Any) -> Any:
        if not isinstance(body, dict) or set(body) - {"text", "gesture", "key"}:
            raise Refused(400, "expected {text, gesture, key}")
        return conductor.reply(token, body.get("text"), body.get("gesture", ""), body.get("key"))

    def answer(token: str, body: Any) -> Any:
        if not isinstance(body, dict) or set(body) != {"answers"}:
            raise Refused(400, "expected {answers}")
        return conductor.answer(token, body["answers"])

    def withdraw(token: str, body: Any) -> Any:
        return conductor.withdraw(token)

    async def gesture(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in descriptions:
            return PlainTextResponse("no such gesture", status_code=404)
        svg = drawing(name, descriptions[name], own=pictograms)
        return Response(svg, media_type="image/svg+xml", headers={"Cache-Control": "max-age=3600"})

    async def export(request: Request) -> Response:
        refused = limiter.refuse("admin", request)
        if refused is not None:
            return refused
        given = request.headers.get("authorization", "")
        if not hmac.compare_digest(given.encode(), f"Bearer {secret}".encode()):
            return JSONResponse({"error": "the results need the secret given at start-up"}, status_code=401)
        from hmarl.serve.export import records

        rows = await run_in_threadpool(records, conductor.store)
        text = "".join(json.dumps(row, ensure_ascii=False) + "\n" for row in rows)
        return Response(text, media_type="application/x-ndjson")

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

    middleware = [Middleware(_Headers)]
    if allowed_hosts is not None:
        middleware.append(Middleware(TrustedHostMiddleware, allowed_hosts=allowed_hosts))
    import sqlalchemy as sa

    app = Starlette(
        routes=routes,
        lifespan=lifespan,
        middleware=middleware,
        exception_handlers={sa.exc.OperationalError: _unavailable},
    )
    app.state.conductor = conductor
    return app


ALREADY_STARTED = (
    "This study was already started with your id, in another browser. Please go back to that browser (or to "
    "the link you were given there) to continue: a study is taken once."
)
UNAVAILABLE = "The study's server cannot store anything right now. Please try again in a minute."


def _printable(text: str) -> bool:
    return 0 < len(text) <= 128 and text.isprintable()


def _resumable(conductor: Conductor, held: str, external: str | None) -> str:
    """Whether the consent page is the browser's own session (`theirs`: its cookie opens it, and it is the
    link's id's, if there is one), another browser's (`taken`: the link's id is known, the cookie is not
    its), or a new arrival (`new`)."""
    store = conductor.store
    if external is None:
        return "theirs" if conductor.opens(held) else "new"
    mine = store.participant(held) if 16 <= len(held) <= 64 else None
    known = store.participant_by_external(external)
    if known is None:
        return "new"
    return "theirs" if mine is not None and mine.id == known.id else "taken"


class _Limiter:
    """Requests per client within a window (`limits`, kind: (requests, seconds)): a sliding window of each
    client's recent times."""

    def __init__(self, clock: Any, limits: dict[str, tuple[int, float]]) -> None:
        self.clock, self.limits = clock, limits
        self._seen: dict[tuple[str, str], deque[float]] = {}
        self._guard = threading.Lock()

    def refuse(self, kind: str, request: Request) -> Response | None:
        most, window = self.limits[kind]
        client = request.client.host if request.client is not None else "unknown"
        now = self.clock()
        with self._guard:
            if len(self._seen) > 100_000:  # a flood of addresses: forget the oldest windows
                self._seen.clear()
            seen = self._seen.setdefault((kind, client), deque())
            while seen and seen[0] <= now - window:
                seen.popleft()
            if len(seen) >= most:
                wait = int(seen[0] + window - now) + 1
                return JSONResponse(
                    {"error": f"too many requests from this address: try again in {wait} s"},
                    status_code=429, headers={"Retry-After": str(wait)},
                )  # fmt: skip
            seen.append(now)
        return None


class _Headers:
    """The security headers on every response (pages, the API, assets, errors), where it has not set its
    own."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def sending(message: Any) -> None:
            if message["type"] == "http.response.start":
                given = {name.lower() for name, _ in message.get("headers", [])}
                extra = [
                    (k.lower().encode(), v.encode())
                    for k, v in HEADERS.items()
                    if k.lower().encode() not in given
                ]
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, sending)


async def _unavailable(request: Request, error: Exception) -> Response:
    print(f"hmarl serve: the database cannot be written ({str(error).splitlines()[0][:200]}): "
          f"answered {request.url.path} with 503", file=sys.stderr, flush=True)  # fmt: skip
    if request.url.path.startswith("/api/"):
        return JSONResponse({"error": UNAVAILABLE}, status_code=503, headers={"Retry-After": "60"})
    return _error_page(503, UNAVAILABLE)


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
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return _refusal(Refused(400, "the body is not JSON"))
    if _depth(text) > MAX_DEPTH:
        return _refusal(Refused(400, f"the body is nested deeper than {MAX_DEPTH}"))
    try:
        return json.loads(text) if text else {}
    except (json.JSONDecodeError, RecursionError):
        return _refusal(Refused(400, "the body is not JSON"))


def _depth(text: str) -> int:
    """The deepest nesting of brackets in a JSON text, outside its strings."""
    depth = deepest = 0
    inside = escaped = False
    for char in text:
        if inside:
            if escaped:
                escaped = False
            elif char == "\\":
                escaped = True
            elif char == '"':
                inside = False
        elif char == '"':
            inside = True
        elif char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth -= 1
    return deepest


def _refusal(refused: Refused) -> JSONResponse:
    body = {"error": refused.message, **refused.extra}
    return JSONResponse(body, status_code=refused.status)


def _why(refused: Refused) -> str:
    if refused.status == 410:
        code = refused.extra.get("return_code")
        back = f" Please return the study with the code {code}." if code else ""
        return f"This session has expired. Thank you for your time.{back}"
    return "There is no such session: it may have been withdrawn, or the link is not complete."


def _error_page(status: int, message: str) -> HTMLResponse:
    text = (
        '<!doctype html><html lang="en"><head><meta charset="utf-8"><title>Not available</title>'
        f'<link rel="stylesheet" href="/assets/style.css"></head><body><main><section class="card">'
        f"<p>{html.escape(message)}</p></section></main></body></html>"
    )
    return HTMLResponse(text, status_code=status)
