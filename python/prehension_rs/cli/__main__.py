"""``python -m prehension_rs.cli``: the same as the ``prehension-rs`` command."""

import sys

from prehension_rs.cli import main

sys.exit(main())
