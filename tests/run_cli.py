"""Entry point for tests that run the CLI in a subprocess (honours PREHENSION_FAKE_NATIVE)."""

import os
import sys
from pathlib import Path

if os.environ.get("PREHENSION_FAKE_NATIVE") == "1":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import fake_native

    sys.modules["prehension_rs._native"] = fake_native

from prehension_rs.cli import main

sys.exit(main())
