"""``python -m exostab``: the same command line as ``exostab``."""

from __future__ import annotations

import sys

from exostab.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
