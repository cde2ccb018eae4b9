"""Command-line interface (top layer).

See ``docs/conventions.md``.
"""
