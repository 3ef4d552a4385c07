"""``python -m quartercar_mj``: the ``quartercar`` command.

``python -m`` puts the current folder first on ``sys.path``; it is taken off before any
command runs, so a module lying beside a study file (``helper_law.py``) is not imported
in place of an installed one, as with the ``quartercar`` console script.
"""

import os
import sys

if not sys.flags.safe_path and sys.path and sys.path[0] in ("", os.getcwd()):
    del sys.path[0]

from .app.cli import main  # noqa: E402 (after the path is made safe)

raise SystemExit(main())
