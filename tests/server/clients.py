"""The console answers loopback Host names only (DNS rebinding), so in-process test clients talk
to it as a browser on this machine would: http://127.0.0.1:8000, not Starlette's 'testserver'."""

from __future__ import annotations

from typing import Any
from urllib.parse import urljoin

from fastapi import FastAPI
from fastapi.testclient import TestClient

LOCAL = "http://127.0.0.1:8000"


class LocalClient(TestClient):
    """Starlette's test client with a loopback Host on HTTP and websockets alike (its
    ``websocket_connect`` would otherwise say ``Host: testserver``)."""

    def websocket_connect(self, url: str, subprotocols: Any = None, **kwargs: Any) -> Any:
        return super().websocket_connect(urljoin(LOCAL.replace("http", "ws", 1), url), subprotocols, **kwargs)


def local_client(app: FastAPI, **kwargs: Any) -> LocalClient:
    return LocalClient(app, base_url=LOCAL, **kwargs)
