// Starts Swagger UI on /docs (a file, not an inline script: the page's CSP runs no inline code).
// In token mode "Try it out" sends the token the console's page keeps for this origin.
const token = localStorage.getItem("tmdc_token");
window.ui = SwaggerUIBundle({
  url: document.currentScript.dataset.spec,
  dom_id: "#swagger-ui",
  layout: "BaseLayout",
  deepLinking: true,
  showExtensions: true,
  showCommonExtensions: true,
  presets: [SwaggerUIBundle.presets.apis, SwaggerUIBundle.SwaggerUIStandalonePreset],
  requestInterceptor: (req) => {
    if (token) req.headers.Authorization = `Bearer ${token}`;
    return req;
  },
});
