"""``python -m pingrasp``: the command line (see :mod:`pingrasp.cli`)."""

from .cli import main

raise SystemExit(main())
