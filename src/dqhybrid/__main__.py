"""``python -m dqhybrid``: the command-line interface."""

from dqhybrid.cli.main import main

raise SystemExit(main())
