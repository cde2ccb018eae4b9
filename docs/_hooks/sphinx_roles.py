"""Griffe extension: the docstrings' Sphinx roles become mkdocstrings cross-references at build time.

The docstrings of ``src/`` are written with Sphinx roles (``:class:`Plant```, ``:func:`~dqhybrid.systems.simulate```,
``:meth:`.summary```, ``:math:`x^+```); mkdocstrings renders Markdown and would show them as raw text.
mkdocs.yml loads this file as a griffe extension of the mkdocstrings Python handler, so that each
docstring is rewritten when griffe has loaded the package, and the sources stay as they are:

* a reference role (``class``, ``func``, ``meth``, ``attr``, ``data``, ``mod``, ``exc``, ``obj``, ``const``,
  also with the ``py:`` domain) whose target the API pages give an anchor (an entry ``::: path`` or
  a public member of one, a module section's ``[](){#dqhybrid.module}``) becomes the autorefs
  cross-reference ``[`Name`][dqhybrid.full.path]`` (a link, checked by ``mkdocs build --strict``);
* one whose target is not rendered (a private helper, numpy, the standard library) or cannot be
  resolved becomes plain code ```Name```, never a broken link;
* ``:math:`...``` becomes inline math ``\\(...\\)`` (``pymdownx.arithmatex``, typeset by MathJax);
* any other role (``:ref:``, ``:doc:``) becomes plain code.

A target is resolved as Sphinx does: ``~a.b.C`` shows ``C``; ``Title <target>`` shows ``Title``; ``!name`` is
never linked; a short or relative name (``Plant``, ``.simulate``, ``Solution.summary``) is looked up in the
owner's class, then its module and the modules above it, then among the rendered names it ends (unique
match only). ``tests/test_docs_site.py`` tests the conversion; ``docs/_hooks/check_site.py`` checks that the
built site has no raw role left. How to write cross-references: ``docs/conventions.md``.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

API_DIR = Path(__file__).resolve().parents[1] / "api"

log = logging.getLogger("mkdocs.hooks.sphinx_roles")

#: The roles that name a Python object (Sphinx's Python domain).
REFERENCE_ROLES = frozenset({"class", "func", "meth", "attr", "data", "mod", "exc", "obj", "const", "type"})

#: ``:role:`content``` with an optional domain (``:py:func:``); the content may span lines of one paragraph.
ROLE_RE = re.compile(r"(?<![\w`:]):(?:(?P<domain>[a-z]+):)?(?P<role>[a-z]+):`(?P<content>[^`]+?)`(?!`)")

#: A numpy section item's first line: ``name : type`` (``*args, **kwargs : type``), the type shown as code.
_TYPE_LINE = re.compile(r"^(?P<item>[ \t]*\*{0,2}\w+(?:, *\*{0,2}\w+)* : )(?P<type>.*:`.*)$", re.M)
_TITLED = re.compile(r"^(?P<title>.*?)\s*<(?P<target>[^<>]+)>$", re.S)
_ANCHOR = re.compile(r"^\[\]\(\)\{#(dqhybrid[\w.]*)\}\s*$", re.M)
_DIRECTIVE = re.compile(r"^::: *(?P<path>[A-Za-z_][\w.]*)[ \t]*\n(?P<options>(?:[ \t]+\S.*\n?)*)", re.M)


def _parts(match: re.Match[str]) -> tuple[str, str | None]:
    """A role's shown title and the target to link to (None: never linked)."""
    content = " ".join(match["content"].split())
    if match["role"] not in REFERENCE_ROLES or match["domain"] not in (None, "py"):
        return content, None
    if titled := _TITLED.match(content):
        title, target = titled["title"], titled["target"].strip()
    else:
        title = target = content
        if target.startswith("!"):
            return target[1:].lstrip("~."), None
        if target.startswith("~"):
            target = target[1:]
            title = target.rpartition(".")[2]
    return title.lstrip("."), target.lstrip(".")  # .name: Sphinx's "search the name's suffix"


def convert(text: str, resolve: Callable[[str], str | None]) -> str:
    """``text`` with every Sphinx role replaced (see the module docstring).

    ``resolve(target)`` returns the rendered identifier a target links to, or None for plain code;
    ``target`` is the name as written, less any ``~``, ``!``, leading ``.`` or title. In the type of
    a numpy section item (``frames : see :func:`plot_manipulator```), which mkdocstrings shows as
    code, a role becomes its bare title.
    """

    def repl(match: re.Match[str]) -> str:
        if match["role"] == "math":
            return f"\\({match['content'].strip()}\\)"
        title, target = _parts(match)
        identifier = resolve(target) if target else None
        return f"[`{title}`][{identifier}]" if identifier else f"`{title}`"

    def in_type(line: re.Match[str]) -> str:
        return line["item"] + ROLE_RE.sub(
            lambda m: " ".join(m["content"].split()) if m["role"] == "math" else _parts(m)[0], line["type"]
        )

    return ROLE_RE.sub(repl, _TYPE_LINE.sub(in_type, text))


# --- which identifiers the API pages render ---------------------------------------------------------------


def directives(api_dir: Path = API_DIR) -> list[tuple[str, bool, bool]]:
    """``(path, with_members, with_heading)`` for every ``::: path`` of ``api_dir/*.md``.

    ``with_members`` is False for ``members: false``, ``with_heading`` for ``show_root_heading: false``
    (mkdocstrings then gives the object no heading, so no anchor to link to).
    """
    out = []
    for page in sorted(api_dir.glob("*.md")):
        for m in _DIRECTIVE.finditer(page.read_text(encoding="utf-8")):
            options = m["options"]
            members = not re.search(r"^\s*members:\s*(false|\[\s*\])\s*$", options, re.M)
            heading = not re.search(r"^\s*show_root_heading:\s*false\s*$", options, re.M)
            out.append((m["path"], members, heading))
    return out


def anchors(api_dir: Path = API_DIR) -> list[str]:
    """Every autorefs Markdown anchor ``[](){#dqhybrid.path}`` of ``api_dir/*.md`` (a module's section)."""
    return [a for page in sorted(api_dir.glob("*.md")) for a in _ANCHOR.findall(page.read_text(encoding="utf-8"))]


def _get(collection: Any, path: str) -> Any | None:
    try:
        obj = collection[path]
        return obj.final_target if obj.is_alias else obj
    except Exception:  # KeyError, AliasResolutionError, CyclicAliasError: not an object griffe can reach
        return None


def _public_members(obj: Any) -> Iterator[tuple[str, Any]]:
    for name, member in obj.members.items():
        if name.startswith("_"):
            continue
        if obj.is_module and member.is_alias and not member.is_exported:
            continue  # an import: mkdocstrings renders a module's aliases only when __all__ lists them
        target = _get(obj, name) if member.is_alias else member
        if target is not None:
            yield name, target


def rendered(collection: Any, api_dir: Path = API_DIR) -> dict[str, str]:
    """Every identifier the API pages give an anchor -> the canonical path of its object.

    An entry ``::: P`` renders ``P`` (unless ``show_root_heading: false``) and, unless ``members: false``,
    its public members (the ``filters: ["!^_"]`` of mkdocs.yml), recursively; ``[](){#P}`` anchors ``P``.
    """
    out: dict[str, str] = {}

    def add(path: str, obj: Any, members: bool, heading: bool = True) -> None:
        if heading:
            out.setdefault(path, obj.canonical_path)
        if members and (obj.is_class or obj.is_module):
            for name, member in _public_members(obj):
                add(f"{path}.{name}", member, member.is_class)

    for path in anchors(api_dir):
        if (obj := _get(collection, path)) is not None:
            out.setdefault(path, obj.canonical_path)
    for path, members, heading in directives(api_dir):
        if (obj := _get(collection, path)) is not None:
            add(path, obj, members, heading)
    return out


class Resolver:
    """Maps a role's target, as written in the docstring of ``owner``, to a rendered identifier."""

    def __init__(self, collection: Any, rendered_ids: dict[str, str]) -> None:
        self.collection = collection
        self.rendered = rendered_ids
        self.by_canonical: dict[str, str] = {}
        for identifier, canonical in rendered_ids.items():
            self.by_canonical.setdefault(canonical, identifier)
        self.unresolved: set[str] = set()

    def identifier_of(self, obj: Any) -> str | None:
        if obj.path in self.rendered:
            return obj.path
        return self.by_canonical.get(obj.canonical_path)

    def resolve(self, target: str, owner: Any) -> str | None:
        target = target.lstrip(".")
        if not re.fullmatch(r"[A-Za-z_][\w.]*", target):
            return None
        scope = owner if (owner.is_class or owner.is_module) else owner.parent
        while scope is not None:  # the owner's class, its module, the modules above it
            if (obj := _get(scope, target)) is not None:
                return self.identifier_of(obj)  # found, maybe private: then plain code, never another object
            scope = scope.parent
        if (obj := _get(self.collection, target)) is not None:
            return self.identifier_of(obj)
        prefix, _, last = target.rpartition(".")
        ends = [i for i in self.rendered if i == target or i.endswith("." + target)]
        # a lazy re-export: dqhybrid.plots.plot_solution is dqhybrid.plots.solution.plot_solution
        if not ends and prefix:
            ends = [i for i in self.rendered if i.startswith(prefix + ".") and i.endswith("." + last)]
        objects = {self.rendered[i] for i in ends}
        if len(objects) == 1:
            return self.by_canonical[objects.pop()]
        self.unresolved.add(target)
        return None


def convert_package(pkg: Any, collection: Any, api_dir: Path = API_DIR) -> Resolver:
    """Rewrite the docstring of every object of ``pkg`` (not its aliases); return the resolver used."""
    resolver = Resolver(collection, rendered(collection, api_dir))
    seen: set[int] = set()

    def walk(obj: Any) -> None:
        if obj.is_alias or id(obj) in seen:
            return
        seen.add(id(obj))
        if obj.docstring is not None and ":" in obj.docstring.value:
            obj.docstring.value = convert(obj.docstring.value, lambda target: resolver.resolve(target, obj))
        for member in obj.members.values():
            walk(member)

    walk(pkg)
    return resolver


try:
    from griffe import Extension
except ImportError:  # pragma: no cover - griffe comes with the docs extra
    Extension = object  # type: ignore[assignment,misc]


class SphinxRoles(Extension):  # type: ignore[misc,valid-type]
    """The griffe extension mkdocs.yml loads (``extensions: [docs/_hooks/sphinx_roles.py:SphinxRoles]``)."""

    def on_package(self, *, pkg: Any, loader: Any, **kwargs: Any) -> None:
        resolver = convert_package(pkg, loader.modules_collection)
        if resolver.unresolved:
            log.debug(
                "Sphinx roles shown as plain code (no rendered target): %s", ", ".join(sorted(resolver.unresolved))
            )
