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
const wasm = await (await fetch(tag.dataset.zstd)).arrayBuffer();
globalThis.__viserZstdWasm = await WebAssembly.compile(wasm);
await import(tag.dataset.app);
