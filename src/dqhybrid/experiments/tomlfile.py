r"""The one TOML reader of dqhybrid's files: scenario files and sweep files.

Both file kinds are read by :func:`read_toml`, so a malformed file reads the same whichever it is:
one line ``FILE:LINE: malformed TOML: what (column C)``, raised as the file kind's own error
(:class:`~dqhybrid.experiments.scenario.ScenarioError`,
:class:`~dqhybrid.montecarlo.sweep.SweepError`: both ``ValueError``). It imports nothing of the
library, so a sweep reads its file without loading the scenario parser. See ``docs/conventions.md``.
"""

from __future__ import annotations

import re
import tomllib
from typing import Any

__all__ = ["read_toml"]

_LINE_RE = re.compile(r"\s*\(at line (\d+), column (\d+)\)")
_END_RE = re.compile(r"\s*\(at end of document\)")


def read_toml(text: str, source: str, error: type[ValueError]) -> dict[str, Any]:
    r"""The document of TOML ``text``; ``error("SOURCE:LINE: malformed TOML: ... (column C)")`` if malformed.

    Examples
    --------
    >>> read_toml('a = 1', "ok.toml", ValueError)
    {'a': 1}
    >>> read_toml('a = 1\nb = ]', "bad.toml", ValueError)
    Traceback (most recent call last):
    ...
    ValueError: bad.toml:2: malformed TOML: Invalid value (column 5)
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = _LINE_RE.search(msg)
        line = m.group(1) if m else str(max(1, len(text.splitlines())))  # else: at the end of the document
        where = f"{source}:{line}"
        msg = _END_RE.sub("", _LINE_RE.sub("", msg)).strip() + (f" (column {m.group(2)})" if m else " (at the end)")
        raise error(f"{where}: malformed TOML: {msg}") from None
