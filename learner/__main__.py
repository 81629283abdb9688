"""``python -m learner learn …`` / ``python -m learner bench abstract|bbob …``."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
