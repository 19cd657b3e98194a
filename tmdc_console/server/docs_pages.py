"""/docs (Swagger UI) and /redoc from assets shipped in a wheel, with no inline script.

Labs and airfields are often offline, so the pages' scripts come from ``fastapi-offline``'s
wheel, not a CDN. FastAPI's own Swagger page starts Swagger UI from an inline script, which the
console's Content-Security-Policy refuses (see :mod:`.headers`): here it is started from
``web/swagger-init.js``. There is no OAuth redirect page: the console has no OAuth.
"""

from __future__ import annotations

import html
from pathlib import Path

import fastapi_offline
from fastapi import APIRouter, FastAPI
from fastapi.openapi.docs import get_redoc_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

ASSETS = Path(fastapi_offline.__file__).parent / "static"
ASSET_URL = "/static-offline-docs"


def mount_docs(app: FastAPI) -> None:
    """Add /docs, /redoc and their assets to ``app`` (made with ``docs_url=None, redoc_url=None``)."""
    title = html.escape(app.title)
    app.mount(ASSET_URL, StaticFiles(directory=ASSETS), name="static-offline-docs")
    router = APIRouter(include_in_schema=False)

    @router.get("/docs")
    def swagger() -> HTMLResponse:
        return HTMLResponse(
            f"""<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title} - Swagger UI</title>
<link rel="stylesheet" href="{ASSET_URL}/swagger-ui.css">
<link rel="icon" href="/favicon.ico">
</head>
<body>
<div id="swagger-ui"></div>
<script src="{ASSET_URL}/swagger-ui-bundle.js"></script>
<script src="/web/swagger-init.js" data-spec="{app.openapi_url}"></script>
</body>
</html>
"""
        )

    @router.get("/redoc")
    def redoc() -> HTMLResponse:
        return get_redoc_html(
            openapi_url=str(app.openapi_url),
            title=f"{app.title} - ReDoc",
            redoc_js_url=f"{ASSET_URL}/redoc.standalone.js",
            redoc_favicon_url="/favicon.ico",
            with_google_fonts=False,
        )

    app.include_router(router)
