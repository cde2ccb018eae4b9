// Typesets the inline math of the API pages (pymdownx.arithmatex, generic mode: <span class="arithmatex">\(...\)</span>,
// from the docstrings' :math: roles). MathJax 3 is loaded only on a page that has some and no MathJax of its own
// (the tutorials' pages bring MathJax 2 with mkdocs-jupyter).
(function () {
  if (window.MathJax || !document.querySelector(".arithmatex")) return;
  window.MathJax = {
    tex: { inlineMath: [["\\(", "\\)"]], displayMath: [["\\[", "\\]"]], processEscapes: true, processEnvironments: true },
    options: { ignoreHtmlClass: ".*|", processHtmlClass: "arithmatex" },
  };
  var script = document.createElement("script");
  script.src = "https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-chtml.js";
  script.async = true;
  document.head.appendChild(script);
})();
