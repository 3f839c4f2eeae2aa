// The site's math: pymdownx.arithmatex (generic mode) writes each formula as \( ... \) (inline)
// or \[ ... \] (display) inside an element of class "arithmatex"; KaTeX renders it in place.
// A formula KaTeX cannot parse is shown in red (class "katex-error"), which the docs' browser
// test counts as a failure.
function renderMath(root) {
  for (const element of root.querySelectorAll(".arithmatex")) {
    const source = element.textContent.trim();
    const display = source.startsWith("\\[");
    katex.render(source.slice(2, -2), element, { displayMode: display, throwOnError: false });
  }
}

if (document.readyState === "loading") {
  document.addEventListener("DOMContentLoaded", () => renderMath(document));
} else {
  renderMath(document);
}
