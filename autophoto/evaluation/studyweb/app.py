"""The study's web app (FastAPI): a consent page, the study page, a small JSON API, the photographs.

Routes:

* ``GET /``: the consent and instructions page; a browser that holds the session of a
  participant who has not finished (its cookie, kept :data:`COOKIE_MAX_AGE_S`) is sent back to
  its study page (close the tab, come back, go on). A participant's session ends with their last
  answer (the cookie is removed then): the next visitor starts a new participant;
* ``GET /new``: the experimenter's link between two people at one browser: ends the browser's
  session (removes the cookie) and opens the consent page for the next participant (the one
  before can still go on from their own page's address);
* ``POST /api/start`` ``{"consent": true}``: a new participant; sets the session cookie and
  returns ``{"token", "url"}`` (``/s/<token>``, the page to come back to from any browser);
* ``GET /s/<token>``: the study page (photographs side by side, left / same / right buttons, the
  keys left arrow / down arrow or S / right arrow, a progress bar);
* ``GET /api/s/<token>/next``: ``{"position", "total", "done", "item": {"id", "left", "right"}}``,
  once done ``{"position", "total", "done": true, "code"}`` (the completion code);
* ``POST /api/s/<token>/answer`` ``{"position", "item", "answer", "response_ms"}``: the answer is
  committed to the database, then the next item is returned. Refused with a 4xx and nothing
  written: an unknown token (403), an item that is not the one shown now or an answer given twice
  (409, so a replayed or double submission writes nothing), a malformed item, answer or field
  (422), a body over :data:`MAX_BODY_BYTES` (413);
* ``GET /img/<name>.png``: the photographs, under the random link names of the participant's
  plan (a sentinel's two sides are two links; no ETag or modification time that would match);
  ``/static/...``: the page's script and style sheet.

Every request passes :class:`HostCheck` first (a Host that is not this server's: 421; a foreign
Origin: 403), so a web page elsewhere cannot reach the study through a rebound DNS name.

``allow_simulated``: ``/api/start`` also takes ``"simulated": {...}`` (a note on the panel
participant, stored with it): only for the in-process server of ``autophoto study simulate``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field

from .store import Study, StudyError

STATIC = Path(__file__).resolve().parent / "static"
#: The largest request body accepted (an answer is ~100 bytes).
MAX_BODY_BYTES = 4096
COOKIE = "autophoto_study"
#: How long a browser keeps a session that has not finished (a participant's last answer ends it at once).
COOKIE_MAX_AGE_S = 4 * 3600
#: The names this machine's loopback is reached by: a Host header must be one of them (with the
#: port served), the name the server was started with, or the address the connection reached.
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
SAFE_METHODS = ("GET", "HEAD", "OPTIONS")


def host_name(host: str) -> str:
    """``host`` as a Host header names it: lower case, an IPv6 address in brackets."""
    host = str(host).strip().lower()
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


class HostCheck:
    """ASGI middleware against DNS rebinding: a request whose Host header is not this server's
    (one of :data:`LOOPBACK_NAMES`, the ``hosts`` it serves under, or the IP address the connection
    reached, each with the port served) gets 421; a request with an Origin header that is not
    ``http://`` and such a host gets 403 (browsers send Origin on every state-changing request)."""

    def __init__(self, app, hosts=()):
        self.app = app
        self.names = {host_name(h) for h in (*LOOPBACK_NAMES, *hosts) if h}

    def allowed(self, scope) -> set[str]:
        server = scope.get("server") or (None, None)
        names = set(self.names) | ({host_name(server[0])} if server[0] else set())
        port = server[1]
        return {f"{n}:{port}" for n in names} | (names if port in (80, None) else set())

    @staticmethod
    async def _reject(send, status: int, message: str) -> None:
        body = json.dumps({"error": message}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"cache-control", b"no-store")]})
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers", ()))
        allowed = self.allowed(scope)
        host = headers.get(b"host", b"").decode("latin-1").strip().lower()
        if host not in allowed:
            return await self._reject(send, 421, f"this server does not serve the host {host!r}: open the study at "
                                                 "the address `autophoto study serve` printed")
        origin = headers.get(b"origin")
        if origin is not None or scope.get("method") not in SAFE_METHODS and \
                headers.get(b"sec-fetch-site", b"").lower() == b"cross-site":
            text = (origin or b"").decode("latin-1").strip().lower()
            scheme, _, rest = text.partition("://")
            if scheme != "http" or rest not in allowed:
                return await self._reject(send, 403, f"refused a request from another site (Origin {text or '?'!r})")
        return await self.app(scope, receive, send)


class BodyLimit:
    """ASGI middleware: a request whose body is over ``max_bytes`` (declared in Content-Length or
    streamed) gets 413 before the app sees it."""

    def __init__(self, app, max_bytes: int = MAX_BODY_BYTES):
        self.app, self.max_bytes = app, int(max_bytes)

    async def _reject(self, send) -> None:
        body = b'{"error": "request body too large (at most %d bytes)"}' % self.max_bytes
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = self.max_bytes + 1
                if declared > self.max_bytes:
                    return await self._reject(send)
        chunks, size, more = [], 0, True
        while more:  # read the whole (small) body here, counting: a chunked body cannot slip past
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return None
            chunk = msg.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                return await self._reject(send)
            chunks.append(chunk)
            more = msg.get("more_body", False)
        body, sent = b"".join(chunks), False

        async def replay():
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        return await self.app(scope, replay, send)


class Start(BaseModel):
    """``POST /api/start``: consent given (and, for the simulate command, a note on the panel participant)."""

    model_config = ConfigDict(extra="forbid")
    consent: Literal[True]
    simulated: dict | None = None


class Answer(BaseModel):
    """``POST /api/s/<token>/answer``: one answer to the item at ``position``."""

    model_config = ConfigDict(extra="forbid")
    position: int = Field(ge=0, le=1_000_000)
    item: str = Field(max_length=16)
    answer: Literal["left", "right", "tie"]
    response_ms: int | None = Field(default=None, ge=0, le=24 * 3600 * 1000)


def make_app(db, allow_simulated: bool = False, max_body_bytes: int = MAX_BODY_BYTES, hosts=()):
    """The ASGI app serving the study in database ``db`` (made by
    :func:`~autophoto.evaluation.studyweb.store.prepare_study`); ``hosts``: names it is served
    under besides the loopback ones (``--host``; see :class:`HostCheck`)."""
    study = Study(db)

    app = FastAPI(title="AutoPhoto preference study", docs_url=None, redoc_url=None, openapi_url=None)
    app.state.study = study

    @app.exception_handler(StudyError)
    async def study_error(request, exc: StudyError):
        return JSONResponse({"error": str(exc)}, status_code=exc.status)

    @app.exception_handler(RequestValidationError)
    async def invalid(request, exc: RequestValidationError):
        why = "; ".join(f"{'.'.join(str(x) for x in e.get('loc', ())[1:]) or 'body'}: {e.get('msg')}"
                        for e in exc.errors()[:5])
        return JSONResponse({"error": f"invalid request ({why})"}, status_code=422)

    @app.middleware("http")
    async def headers(request, call_next):
        response = await call_next(request)
        response.headers.setdefault("Cache-Control", "no-store")
        response.headers["X-Content-Type-Options"] = "nosniff"
        response.headers["Referrer-Policy"] = "no-referrer"
        response.headers["Content-Security-Policy"] = "default-src 'self'; img-src 'self'; frame-ancestors 'none'"
        return response

    def page(name: str, status: int = 200):
        return FileResponse(STATIC / name, status_code=status, media_type="text/html")

    @app.get("/")
    def consent(request: Request):
        token = request.cookies.get(COOKIE)
        if token and study.session(token) == "active":
            return RedirectResponse(f"/s/{token}", status_code=303)
        response = page("consent.html")
        if token is not None:  # a finished (or foreign) session: the next visitor is a new participant
            response.delete_cookie(COOKIE)
        return response

    @app.get("/new")
    def new_participant():
        response = RedirectResponse("/", status_code=303)
        response.delete_cookie(COOKIE)
        return response

    @app.get("/api/info")
    def info():
        return {"pairs": len(study.pairs), "sentinels": int(study.meta["n_sentinels"]),
                "items": len(study.pairs) + int(study.meta["n_sentinels"])}

    @app.post("/api/start", status_code=201)
    def start(body: Start):
        if body.simulated is not None and not allow_simulated:
            raise StudyError(403, "simulated participants join only through `autophoto study simulate`")
        token = (study.new_participant("simulated", body.simulated) if body.simulated is not None
                 else study.new_participant())
        response = JSONResponse({"token": token, "url": f"/s/{token}"}, status_code=201)
        response.set_cookie(COOKIE, token, max_age=COOKIE_MAX_AGE_S, httponly=True, samesite="strict")
        return response

    @app.get("/s/{token}")
    def study_page(token: str):
        if not study.known(token):
            return page("unknown.html", status=403)
        return page("study.html")

    @app.get("/api/s/{token}/next")
    def next_item(token: str):
        return study.next(token)

    @app.post("/api/s/{token}/answer")
    def answer(token: str, body: Answer, request: Request):
        state = study.answer(token, body.position, body.item, body.answer, body.response_ms)
        response = JSONResponse(state)
        if state["done"] and request.cookies.get(COOKIE) == token:
            response.delete_cookie(COOKIE)  # the session ends with the last answer
        return response

    @app.get("/img/{name}")
    def image(name: str):
        path = study.image(name)
        try:
            data = path.read_bytes() if path is not None else None
        except OSError:
            data = None
        if data is None:
            return JSONResponse({"error": f"no photograph {name!r}"}, status_code=404)
        # the bytes only: no ETag or Last-Modified, which would be the same for a sentinel's two sides
        return Response(data, media_type="image/png", headers={"Cache-Control": "private, max-age=86400"})

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    checked = HostCheck(BodyLimit(app, max_body_bytes), hosts)
    checked.study = study  # close its connections once the server has stopped: checked.study.close()
    return checked


__all__ = ["make_app", "BodyLimit", "HostCheck", "MAX_BODY_BYTES", "COOKIE", "COOKIE_MAX_AGE_S", "LOOPBACK_NAMES"]
