"""``python -m jacketctl.cli`` runs the CLI (as ``python -m jacketctl`` and ``jacketctl``)."""

import sys

from . import main

sys.exit(main())
