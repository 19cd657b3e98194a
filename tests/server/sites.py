"""A web site on another origin of this host, for the browser tests of what other sites get
and can do: a real HTTP server on a free loopback port that serves one page and keeps every
request it is sent."""

from __future__ import annotations

import contextlib
import http.server
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field


@dataclass
class Site:
    """The site's URL and the requests it was sent (path and headers of each)."""

    url: str
    seen: list[dict] = field(default_factory=list)


@contextlib.contextmanager
def other_site(html: str = "<html><body>another site</body></html>") -> Iterator[Site]:
    """A server on 127.0.0.1:<free port> answering every GET with ``html``."""
    site = Site("")

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # http.server's name
            site.seen.append({"path": self.path, "headers": dict(self.headers)})
            body = html.encode()
            self.send_response(200)
            self.send_header("content-type", "text/html")
            self.send_header("content-length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    site.url = f"http://127.0.0.1:{httpd.server_address[1]}"
    try:
        yield site
    finally:
        httpd.shutdown()
