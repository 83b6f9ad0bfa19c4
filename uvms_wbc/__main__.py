"""``python -m uvms_wbc``: the same command line as ``uvms-wbc``."""

import sys

from uvms_wbc.cli import main

if __name__ == "__main__":
    sys.exit(main())
