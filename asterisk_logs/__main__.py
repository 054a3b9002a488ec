"""Run the CLI as ``python -m asterisk_logs``."""

import sys

from asterisk_logs.cli import main

sys.exit(main())
