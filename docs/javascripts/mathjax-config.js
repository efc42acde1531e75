// MathJax 3 for pymdownx.arithmatex's generic mode: typeset only the spans and blocks arithmatex
// marks, with the delimiters it writes. The script itself (tex-chtml.js) is copied into the site
// by ci/docs_hooks.py.
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"]],
    displayMath: [["\\[", "\\]"]],
    processEscapes: true,
    processEnvironments: true,
  },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex",
  },
};
