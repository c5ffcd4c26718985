"""``python -m mm_drake.cli ...``: the ``mm-drake`` command line (see :mod:`mm_drake.cli`)."""

import sys

from mm_drake.cli import main

if __name__ == "__main__":
    sys.exit(main())
