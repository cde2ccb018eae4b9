"""``python -m dqhybrid``: the command-line interface.

See ``docs/conventions.md``.
"""

from dqhybrid.cli.main import main

raise SystemExit(main())
