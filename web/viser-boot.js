// Starts viser's client from files, not from an inline script, so that the console's
// Content-Security-Policy can forbid inline code. viser's app instantiates its zstd decoders
// from the compiled module its own loader publishes as globalThis.__viserZstdWasm: do the same,
// then import the app (the page's <script data-zstd data-app> names both files).
const tag = document.querySelector("script[data-app]");

// A software WebGL renderer (SwiftShader, llvmpipe) draws one 3D frame in hundreds of ms on the
// page's one main thread, which every button shares: a tab that never chose a View starts with
// plots only, and the console says why (the View menu turns the 3D view back on).
const VIEW = "viser-user:tmdc_view", AUTO = "viser-user:tmdc_view_auto";
if (localStorage.getItem(VIEW) === null) {
  const gl = document.createElement("canvas").getContext("webgl2") || document.createElement("canvas").getContext("webgl");
  const info = gl && gl.getExtension("WEBGL_debug_renderer_info");
  const renderer = gl ? String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER)) : "no WebGL";
  if (!gl || /swiftshader|llvmpipe|softpipe|software|basic render/i.test(renderer)) {
    localStorage.setItem(VIEW, "plots only");
    localStorage.setItem(AUTO, renderer);
  }
  gl?.getExtension("WEBGL_lose_context")?.loseContext();
}
// Grabbing a slider's thumb must not change its gain. The slider (Mantine's) takes the value
// under the pointer on mousedown, and one pixel is more than one step (alpha_z: 300 steps on
// ~200 px), so a grab moved alpha_z from 0.6 to 0.59 even at the thumb's centre. A press on a
// thumb -- or on the track within a thumb's width of it (the thumb is ~7 px wide) -- is held
// back until the pointer moves 3 px: the drag then starts where the pointer is. A press farther
// along the track still jumps there.
const GRAB_PX = 8;
function grabbed(e) {
  const slider = e.isTrusted && e.target instanceof Element ? e.target.closest(".mantine-Slider-root") : null;
  const thumb = slider && slider.querySelector(".mantine-Slider-thumb");
  if (!thumb) return null;
  const r = thumb.getBoundingClientRect();
  return Math.abs(e.clientX - (r.left + r.width / 2)) <= Math.max(GRAB_PX, r.width) ? thumb : null;
}
let held = null;
document.addEventListener("mousedown", (e) => {
  const thumb = grabbed(e);
  if (!thumb) return;
  e.stopImmediatePropagation();
  e.preventDefault();
  thumb.focus(); // the arrow keys still step it
  held = { thumb, x: e.clientX, y: e.clientY, button: e.button, buttons: e.buttons };
}, true);
document.addEventListener("mousemove", (e) => {
  if (!held || !e.isTrusted || Math.hypot(e.clientX - held.x, e.clientY - held.y) < 3) return;
  const { thumb, button, buttons } = held;
  held = null;
  thumb.dispatchEvent(new MouseEvent("mousedown", { clientX: e.clientX, clientY: e.clientY, bubbles: true, cancelable: true, view: window, button, buttons }));
}, true);
document.addEventListener("mouseup", () => { held = null; }, true);

const wasm = await (await fetch(tag.dataset.zstd)).arrayBuffer();
globalThis.__viserZstdWasm = await WebAssembly.compile(wasm);
await import(tag.dataset.app);
