// The console's landing page: a thin status line above the console, which lives in the frame.
// A file, not an inline script: the page's Content-Security-Policy runs no inline code.

// ?view=plots only|light 3D + plots|3D + plots: the console frame's View, kept by this browser
// (set before the frame's page starts, which reads it)
const view = new URLSearchParams(location.search).get("view");
if (view) localStorage.setItem("viser-user:tmdc_view", view);

// The access token (token mode) arrives in the address's fragment (#token=...), which the
// browser never sends anywhere. It is kept in this origin's storage -- not a cookie, which the
// browser would hand to every port of the host -- and sent only by this origin's own scripts.
const fromLink = new URLSearchParams(location.hash.slice(1)).get("token");
if (fromLink) {
  localStorage.setItem("tmdc_token", fromLink);
  history.replaceState(null, "", location.pathname + location.search);
}
const token = localStorage.getItem("tmdc_token");
const auth = token ? { Authorization: `Bearer ${token}` } : {};

async function ticket() {
  // viser's page cannot send a header: it opens under a ticket in its path instead
  const r = await fetch("/api/session/ticket", { method: "POST", headers: auth });
  if (!r.ok) throw new Error(r.status === 401 ? "the access token is missing or wrong: open the link the console printed" : `HTTP ${r.status}`);
  return r.json();
}

// KILL from the top bar: fired on pointerdown (not on click, which waits for the release), by
// Enter/Space on the focused button, and by Ctrl+Shift+K anywhere on the page, the console's
// frame included; keepalive lets the request leave even if the page is closing. It needs
// nothing from the frame, whose 3D view may be busy.
function kill() {
  const button = document.getElementById("kill");
  button.classList.add("sent");
  fetch("/api/flight/kill", { method: "POST", headers: auth, keepalive: true })
    .then((r) => { button.textContent = r.ok ? "KILLED" : `KILL: HTTP ${r.status}`; })
    .catch(() => { button.textContent = "KILL: not sent"; })
    .finally(() => setTimeout(() => { button.textContent = "KILL"; button.classList.remove("sent"); }, 2000));
}
function onKey(ev) {
  if (ev.ctrlKey && ev.shiftKey && ev.key.toLowerCase() === "k") { ev.preventDefault(); kill(); }
}
document.addEventListener("keydown", onKey, true);

// Open log...: the file is streamed to POST /api/logs/upload (the browser sends it from disk;
// the console writes it to logs/uploads as it arrives, capped), then opened for review: it is A
// on the plots and the Logs tab shows its phases, events and parameter changes.
async function openLog(file) {
  const msg = document.getElementById("logmsg");
  const name = file.name.replace(/[^A-Za-z0-9._-]/g, "_").replace(/^[._-]+/, "") || "log.ulg";
  const say = (text, bad) => { msg.textContent = text; msg.className = bad ? "crash" : ""; };
  const detail = (body, r) => (Array.isArray(body.detail) ? body.detail[0].msg : body.detail) || `HTTP ${r.status}`;
  try {
    say(`uploading ${name} (${(file.size / 1048576).toFixed(1)} MiB)…`);
    const up = await fetch(`/api/logs/upload?name=${encodeURIComponent(name)}`, {
      method: "POST", headers: { ...auth, "content-type": "application/octet-stream" }, body: file,
    });
    const u = await up.json();
    if (!up.ok) return say(`not uploaded: ${detail(u, up)}`, true);
    say(`reviewing ${u.path}…`);
    const r = await fetch("/api/logs/overlay", {
      method: "POST", headers: { ...auth, "content-type": "application/json" }, body: JSON.stringify({ path: u.path }),
    });
    const o = await r.json();
    if (!r.ok) return say(`not opened: ${detail(o, r)}`, true);
    const phases = o.summary.phases.filter((p) => p.kind !== "ground").length;
    say(`${u.name}: ${phases} flight phases, ${o.summary.events.length} events — Logs tab`);
  } catch (e) { say(`not uploaded: ${e.message}`, true); }
}

document.addEventListener("DOMContentLoaded", async () => {
  const picker = document.getElementById("logfile");
  picker.addEventListener("change", () => { if (picker.files.length) openLog(picker.files[0]); picker.value = ""; });
  const el = document.getElementById("state");
  const frame = document.getElementById("console");
  const button = document.getElementById("kill");
  button.addEventListener("pointerdown", (ev) => { if (ev.button === 0) kill(); });
  button.addEventListener("click", (ev) => { if (ev.detail === 0) kill(); }); // Enter or Space
  frame.addEventListener("load", () => {
    try { frame.contentWindow.addEventListener("keydown", onKey, true); } catch (e) { /* not ours */ }
  });
  try {
    const t = await ticket();
    frame.src = t.viser;
    document.getElementById("recordings").href = t.recordings;
    document.getElementById("alone").addEventListener("click", async (ev) => {
      ev.preventDefault(); // a tab of its own gets a ticket of its own
      window.open((await ticket()).viser, "_blank", "noopener");
    });
  } catch (e) {
    el.textContent = `cannot open the console: ${e.message}`;
    el.className = "crash";
    return;
  }
  async function poll() {
    try {
      const s = await (await fetch("/api/session", { headers: auth })).json();
      const ft = s.flight_t == null ? "not armed" : `flight ${s.flight_t.toFixed(1)} s`;
      el.textContent = `${ft} (sim ${s.t.toFixed(1)} s) · x${s.speed} · ${s.flight} · motors ${s.motors} · ${s.preset} · ${s.vehicle}` + (s.crash ? ` · CRASH: ${s.crash}` : "") + (s.alert ? ` · ${s.alert}` : "");
      el.className = s.crash || s.alert ? "crash" : "";
    } catch (e) { el.textContent = "server not reachable"; }
  }
  poll(); setInterval(poll, 1000);
});
