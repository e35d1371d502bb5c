"""``python -m flatnr``: the command line of :mod:`flatnr.cli`."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
