"""``python -m ers7 ...``: the same command line as the ``ers7`` console script.

The command line lives on the top floor (the experimenter's bench, which assembles every
package); ``ers7`` is the ground floor and imports none of them.  So this looks up the installed
``ers7`` console script's entry point and runs it, as the script itself does.
"""

import sys
from importlib.metadata import entry_points


def main() -> int:
    found = entry_points(group="console_scripts", name="ers7")
    if not found:
        print("python -m ers7: the ers7 package is not installed (no 'ers7' console script); "
              "install it with scripts/install.sh or 'pip install -e .'", file=sys.stderr)
        return 2
    return next(iter(found)).load()(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
