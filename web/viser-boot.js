// Starts viser's client from files, not from an inline script, so that the console's
// Content-Security-Policy can forbid inline code. viser's app instantiates its zstd decoders
// from the compiled module its own loader publishes as globalThis.__viserZstdWasm: do the same,
// then import the app (the page's <script data-zstd data-app> names both files).
const tag = document.querySelector("script[data-app]");
const wasm = await (await fetch(tag.dataset.zstd)).arrayBuffer();
globalThis.__viserZstdWasm = await WebAssembly.compile(wasm);
await import(tag.dataset.app);
