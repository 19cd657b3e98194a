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

#: localStorage key (viser's prefix + ours) holding a tab's View: "3D + plots", "light 3D + plots", "plots only"
VIEW_STORAGE_KEY = "viser-user:tmdc_view"

#: the page's own uPlot charts, read back: each chart's series labels, point count, newest x and
#: newest finite value of every series (viser registers every inline chart in __viserTestpoints)
PLOTTED_JS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(({chart}) => {
  const d = chart.data, n = d[0].length;
  const last = (a) => { for (let i = a.length - 1; i >= 0; i--) if (Number.isFinite(a[i])) return a[i]; return null; };
  const finite = (a) => Array.from(a).filter(Number.isFinite).length;
  return {labels: chart.series.map(s => String(s.label)), n, x_last: n ? d[0][n - 1] : null,
          last: d.map(last), finite: d.map(finite), y: [chart.scales.y.min, chart.scales.y.max]};
})"""
