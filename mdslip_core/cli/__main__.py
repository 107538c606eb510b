"""``python -m mdslip_core.cli``: the ``mdslip`` command."""
import sys

from mdslip_core.cli import main

sys.exit(main())
