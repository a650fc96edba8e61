"""The FastAPI app: path functions of a few lines over one Service (docs/live.md).

Bodies are read here, at most :data:`~cdp_symbolic.serve.service.MAX_BODY` bytes, and
parsed as JSON; the Service's work (a robot's search) runs in the thread pool. Every
error is a 4xx JSON ``{"error": "..."}``; the page is three static files, no CDN.
"""

# no ``from __future__ import annotations``: FastAPI reads the path functions'
# annotations (``Request``, imported lazily inside build_app) at definition time
import json
import logging
from importlib import resources
from typing import Any

from cdp_symbolic.serve.service import MAX_BODY, ApiError, Service

log = logging.getLogger("cdp_symbolic.serve")

STATIC = {  # URL path -> (file under serve/static, media type); nothing else is served
    "/": ("index.html", "text/html; charset=utf-8"),
    "/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/style.css": ("style.css", "text/css; charset=utf-8"),
}


def static_files() -> dict[str, tuple[bytes, str]]:
    root = resources.files("cdp_symbolic.serve") / "static"
    return {url: ((root / name).read_bytes(), kind) for url, (name, kind) in STATIC.items()}


def build_app(service: Service) -> Any:
    """The ASGI app over ``service`` (FastAPI is imported here, lazily)."""
    from fastapi import FastAPI, Request
    from fastapi.exceptions import RequestValidationError
    from fastapi.responses import JSONResponse, Response
    from starlette.concurrency import run_in_threadpool
    from starlette.exceptions import HTTPException

    app = FastAPI(title="cdp serve", docs_url=None, redoc_url=None, openapi_url=None)
    files = static_files()

    @app.exception_handler(ApiError)
    async def api_error(_: Request, err: ApiError) -> JSONResponse:
        return JSONResponse({"error": err.message}, status_code=err.status)

    @app.exception_handler(HTTPException)
    async def http_error(_: Request, err: HTTPException) -> JSONResponse:
        return JSONResponse({"error": str(err.detail)}, status_code=err.status_code)

    @app.exception_handler(RequestValidationError)
    async def invalid(_: Request, err: RequestValidationError) -> JSONResponse:
        return JSONResponse({"error": f"invalid request: {err.errors()[:1]}"}, status_code=400)

    @app.exception_handler(Exception)
    async def crash(_: Request, err: Exception) -> JSONResponse:
        log.exception("internal error", exc_info=err)
        return JSONResponse({"error": "internal error (logged by the server)"}, status_code=500)

    async def body(request: Request) -> Any:
        size = request.headers.get("content-length")
        if size is not None and (not size.isdigit() or int(size) > MAX_BODY):
            raise ApiError(413, f"the body is over {MAX_BODY} bytes")
        data = bytearray()
        async for chunk in request.stream():
            data += chunk
            if len(data) > MAX_BODY:
                raise ApiError(413, f"the body is over {MAX_BODY} bytes")
        try:
            return json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as err:
            raise ApiError(400, f"malformed JSON: {err}") from err

    def token(request: Request) -> str | None:
        auth = request.headers.get("authorization", "")
        scheme, _, value = auth.partition(" ")
        return value.strip() if scheme.lower() == "bearer" and value.strip() else None

    def page(url: str) -> Response:
        data, kind = files[url]
        return Response(data, media_type=kind, headers={"Cache-Control": "no-store"})

    for url in STATIC:
        app.add_api_route(url, lambda url=url: page(url), methods=["GET"], include_in_schema=False)

    @app.get("/api/info")
    async def info() -> dict:
        return service.info()

    @app.post("/api/sessions")
    async def create(request: Request) -> dict:
        return await run_in_threadpool(service.create, await body(request))

    @app.get("/api/sessions/{sid}")
    async def state(sid: str, request: Request) -> dict:
        return await run_in_threadpool(service.state, sid, token(request))

    @app.post("/api/sessions/{sid}/human")
    async def human(sid: str, request: Request) -> dict:
        return await run_in_threadpool(service.human, sid, token(request), await body(request))

    @app.get("/api/sessions/{sid}/log")
    async def turns(sid: str, request: Request) -> dict:
        return await run_in_threadpool(service.log, sid, token(request))

    @app.post("/api/sessions/{sid}/answers")
    async def answers(sid: str, request: Request) -> dict:
        return await run_in_threadpool(service.answer, sid, token(request), await body(request))

    return app
