"""The security headers on every HTTP response: what a page of the console may load and run.

Any page in the user's browser is a possible attacker, and the console's own pages show data
it did not write (log and file names, a vehicle's STATUSTEXT, profile names) through viser's
HTML and markdown elements. The policy is the second wall behind escaping that data:

- **Pages** (``/``, ``/viser/``, ``/docs``, ``/redoc``, the static files): scripts only from the
  console's own origin -- no inline script, no inline handler (``<img onerror=...>``), no
  ``javascript:`` URL, no ``eval`` (viser's ``RunJavascriptMessage`` is ``Function(source)()``:
  refused) -- WebAssembly compiled from fetched bytes (viser's zstd decoder:
  ``'wasm-unsafe-eval'``), workers from ``blob:`` (viser's websocket worker), and every
  connection (fetch, websocket) to the console's own origin only, so a page told to connect
  elsewhere (viser's ``?websocket=`` query) cannot. Inline *styles* stay allowed: viser's
  components are styled at run time, and a style cannot run code.
- **Everything else** (the REST API, downloads, the OpenAPI schema): ``sandbox`` and nothing
  allowed, so a file served by the API is never a page with the console's origin, whatever it
  contains.

Both forbid framing by another site (clickjacking onto KILL or ARM) and send no Referer, so a
token or a ticket in a URL does not leave with a link.
"""

from __future__ import annotations

PAGE_POLICY = "; ".join(
    (
        "default-src 'self'",
        "script-src 'self' 'wasm-unsafe-eval'",
        "worker-src 'self' blob:",
        "connect-src 'self' data: blob:",  # data:/blob: are the page's own bytes (viser fetches its inlined wasm and images)
        "img-src 'self' data: blob:",
        "media-src 'self' data: blob:",
        "font-src 'self' data:",
        "style-src 'self' 'unsafe-inline'",
        "object-src 'none'",
        "base-uri 'none'",
        "form-action 'self'",
        "frame-ancestors 'self'",
    )
)
#: API responses and downloads: no page of ours, nothing runs, its own opaque origin
DATA_POLICY = "default-src 'none'; frame-ancestors 'self'; sandbox"
#: paths whose responses are data, not pages (prefixes)
DATA_PATHS = ("/api/", "/openapi.json")

_COMMON = [
    (b"x-frame-options", b"SAMEORIGIN"),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
]
PAGE_HEADERS = [*_COMMON, (b"content-security-policy", PAGE_POLICY.encode())]
DATA_HEADERS = [*_COMMON, (b"content-security-policy", DATA_POLICY.encode())]


def security_headers(path: str) -> list[tuple[bytes, bytes]]:
    """The headers for a response to ``path`` (ASGI's raw header list)."""
    return DATA_HEADERS if path.startswith(DATA_PATHS) else PAGE_HEADERS
