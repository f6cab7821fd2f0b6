"""`python -m twir_mj ...` is the same as the `twir` command."""

import sys

from twir_mj.cli import main

sys.exit(main())
