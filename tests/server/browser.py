"""Headless Chromium as this project's tests and benchmarks drive it (Debian's package)."""

CHROMIUM = "/usr/bin/chromium"
#: flags that work as root in a container; software WebGL needs --enable-unsafe-swiftshader
#: (--use-gl=swiftshader alone gives "WebGL unavailable"), and the network flags stop Chromium
#: calling home on a machine without internet.
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]
