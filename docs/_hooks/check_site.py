"""Check a built documentation site: no Sphinx role is left as raw text.

``python docs/_hooks/check_site.py site`` (run by ``.ci/run`` after ``mkdocs build --strict``) reads
every HTML page of the site and fails (exit 1), naming page and text, where a role such as
``:class:`Plant``` was rendered as text (``:class:<code>Plant</code>``) instead of being converted by
the griffe extension ``docs/_hooks/sphinx_roles.py``. Exit 2: no HTML page found (not a site).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

#: A role as the built HTML shows it: ``:func:`` then the ``<code>`` its backticks became. A role quoted
#: inside code (``<code>:class:`Plant`</code>``, as docs/conventions.md shows one) is not matched.
RAW_ROLE = re.compile(r"(?<![\w:]):(?:py:)?(?:class|func|meth|attr|data|mod|exc|obj|const|type|math|ref|doc):<code>")


def raw_roles(site: Path) -> dict[str, list[str]]:
    """Each page of ``site`` with a raw role -> the first few, with their context."""
    found: dict[str, list[str]] = {}
    for page in sorted(site.rglob("*.html")):
        text = page.read_text(encoding="utf-8", errors="replace")
        hits = [text[max(m.start() - 30, 0) : m.end() + 40].replace("\n", " ") for m in RAW_ROLE.finditer(text)]
        if hits:
            found[page.relative_to(site).as_posix()] = hits
    return found


def main(argv: list[str]) -> int:
    site = Path(argv[1] if len(argv) > 1 else "site")
    if not any(site.rglob("*.html")):
        print(f"check_site: no HTML page under {site} (build it: mkdocs build --strict)", file=sys.stderr)
        return 2
    found = raw_roles(site)
    for page, hits in found.items():
        print(f"{page}: {len(hits)} raw Sphinx role(s), e.g. {hits[0]!r}", file=sys.stderr)
    if found:
        print(
            f"check_site: {sum(map(len, found.values()))} raw Sphinx role(s) on {len(found)} page(s); "
            "docs/_hooks/sphinx_roles.py should have converted them",
            file=sys.stderr,
        )
        return 1
    print(f"check_site: no raw Sphinx role in {site}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
