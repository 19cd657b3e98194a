// The console's landing page: a thin status line above the console, which lives in the frame.
// A file, not an inline script: the page's Content-Security-Policy runs no inline code.

// ?view=plots only|light 3D + plots|3D + plots: the console frame's View, kept by this browser
// (set before the frame's page starts, which reads it)
const view = new URLSearchParams(location.search).get("view");
if (view) localStorage.setItem("viser-user:tmdc_view", view);

document.addEventListener("DOMContentLoaded", () => {
  const el = document.getElementById("state");
  async function poll() {
    try {
      const s = await (await fetch("/api/session")).json();
      const ft = s.flight_t == null ? "not armed" : `flight ${s.flight_t.toFixed(1)} s`;
      el.textContent = `${ft} (sim ${s.t.toFixed(1)} s) · x${s.speed} · ${s.flight} · ${s.preset} · ${s.vehicle}` + (s.crash ? ` · CRASH: ${s.crash}` : "") + (s.alert ? ` · ${s.alert}` : "");
      el.className = s.crash || s.alert ? "crash" : "";
    } catch (e) { el.textContent = "server not reachable"; }
  }
  poll(); setInterval(poll, 1000);
});
