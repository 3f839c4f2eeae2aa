"""``cablesim`` command line entry point (``python -m cablesim.cli``); the commands are
:mod:`cablesim.commands`, one module each."""

from __future__ import annotations

import sys

from cablesim.commands import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
