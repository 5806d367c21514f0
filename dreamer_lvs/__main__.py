"""``python -m dreamer_lvs``: the same as the ``dreamer-lvs`` command."""

import sys

from dreamer_lvs.cli import main

sys.exit(main())
