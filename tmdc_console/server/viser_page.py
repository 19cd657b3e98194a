"""viser's client page as files, so that the console's pages can forbid inline script.

viser ships its client as one ``index.html`` whose inline loader decodes an 88-character
alphabet, inflates a gzip'd zstd WebAssembly decoder, unpacks the zstd-compressed app (a
stylesheet and one ES module) and runs the module as an *inline* script. A page that runs an
inline script cannot carry a Content-Security-Policy that forbids inline script, and viser's
own elements (``GuiHtml``, its markdown) put HTML on the page: one injected
``<img onerror=...>`` would run with the console's origin. So the page is unpacked here, once,
into three files served under content-addressed names, and a page of our own loads them with
``<script src>``: the stylesheet, the zstd decoder (the app instantiates its own decoders from
the compiled module the loader publishes as ``globalThis.__viserZstdWasm``) and the app.

The unpacking reads viser's loader and fails loudly if its layout changes (a viser upgrade
must be looked at, not silently served inline).
"""

from __future__ import annotations

import functools
import gzip
import hashlib
import html
import re
from dataclasses import dataclass
from pathlib import Path

import viser
import zstandard

VISER_PAGE = Path(viser.__file__).parent / "client" / "build" / "index.html"
#: the loader's base-88 alphabet (5 characters per 4 bytes, big-endian)
ALPHABET = "!#$%()*+,-./0123456789:;=?@ABCDEFGHIJKLMNOPQRSTUVWXYZ[\\]^_abcdefghijklmnopqrstuvwxyz{|}~"
_INDEX = {c: i for i, c in enumerate(ALPHABET)}
#: where the page loads the unpacked files from (the relay serves them)
ASSET_PREFIX = "/viser/assets/"
#: our own boot module (in web/): publishes the zstd module, then imports the app
BOOT_SCRIPT = "/web/viser-boot.js"
#: the console's own rules for viser's page (where its toasts go)
CONSOLE_STYLE = "/web/viser-console.css"


class ViserPageError(RuntimeError):
    """viser's page is not laid out as this module expects (a viser upgrade changed its loader)."""


@dataclass(frozen=True)
class Asset:
    """One unpacked file: its bytes, MIME type and content-addressed name."""

    name: str
    body: bytes
    media_type: str


@dataclass(frozen=True)
class ViserPage:
    """The page (no inline script) and the files it loads, by name."""

    html: bytes
    assets: dict[str, Asset]


def decode88(text: str) -> bytes:
    """The loader's base-88 decoding: each 5 characters are 4 bytes; a tail of r characters is r-1."""
    n, r = divmod(len(text), 5)
    out = bytearray()
    for i in range(0, 5 * n, 5):
        v = 0
        for c in text[i : i + 5]:
            v = v * 88 + _INDEX[c]
        out += v.to_bytes(4, "big")
    if r:
        v = 0
        for c in text[5 * n :]:
            v = v * 88 + _INDEX[c]
        out += v.to_bytes(r - 1, "big")
    return bytes(out)


def _asset(stem: str, ext: str, body: bytes, media_type: str) -> Asset:
    digest = hashlib.sha256(body).hexdigest()[:16]
    return Asset(f"{stem}-{digest}.{ext}", body, media_type)


def unpack(page: str) -> ViserPage:
    """Split viser's single-file page into a script-free page and its three files."""
    tag = re.search(r"<script ([^>]*)>(.*?)</script>", page, re.S)
    if tag is None:
        raise ViserPageError("viser's index.html has no loader script")
    attrs = dict(re.findall(r'data-(\w+)="([^"]*)"', tag.group(1)))
    wasm_text = re.search(r'const gzWasm="((?:[^"\\]|\\.)*)"', tag.group(2))
    if not {"p", "ss", "cs"} <= attrs.keys() or wasm_text is None:
        raise ViserPageError("viser's loader no longer carries data-p/data-ss/data-cs and gzWasm")
    try:
        style_size, code_size = int(attrs["ss"]), int(attrs["cs"])
        packed = decode88(html.unescape(attrs["p"]))
        unpacked = zstandard.ZstdDecompressor().decompress(packed, max_output_size=style_size + code_size)
        # the JS string literal escapes only backslashes in this alphabet
        wasm = gzip.decompress(decode88(wasm_text.group(1).replace("\\\\", "\\")))
    except (KeyError, ValueError, zstandard.ZstdError, OSError) as exc:
        raise ViserPageError(f"viser's loader could not be unpacked: {exc}") from exc
    if len(unpacked) != style_size + code_size or not wasm.startswith(b"\0asm"):
        raise ViserPageError("viser's loader unpacked to the wrong sizes")
    css = _asset("viser", "css", unpacked[:style_size], "text/css; charset=utf-8")
    js = _asset("viser", "js", unpacked[style_size:], "text/javascript; charset=utf-8")
    zstd = _asset("zstd", "wasm", wasm, "application/wasm")
    head = page[: tag.start()].replace("<title>Viser</title>", "<title>TMDC Console</title>")
    body = (
        head
        + f'<link rel="stylesheet" href="{ASSET_PREFIX}{css.name}">\n'
        + f'<link rel="stylesheet" href="{CONSOLE_STYLE}">\n'
        + f'<script type="module" src="{BOOT_SCRIPT}" data-zstd="{ASSET_PREFIX}{zstd.name}" data-app="{ASSET_PREFIX}{js.name}"></script>'
        + page[tag.end() :]
    )
    return ViserPage(body.encode("utf-8"), {a.name: a for a in (css, js, zstd)})


@functools.cache
def viser_page() -> ViserPage:
    """The installed viser's page, unpacked once per process (about 30 ms)."""
    return unpack(VISER_PAGE.read_text(encoding="utf-8"))
