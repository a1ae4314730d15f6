"""Entry point for tests that run the CLI in a subprocess."""

import sys

from prehension_rs.cli import main

sys.exit(main())
