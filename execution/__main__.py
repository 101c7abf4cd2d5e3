"""``python -m execution``: the ``parkrangers`` command line."""

import sys

from execution.cli import main

if __name__ == "__main__":
    sys.exit(main())
