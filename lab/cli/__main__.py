"""``python -m lab.cli``: the ``ers7`` command line."""

from lab.cli import main

raise SystemExit(main())
