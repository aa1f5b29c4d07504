"""``python -m resilient_mas_ros.cli``: the ``resilient-mas`` command line."""
import sys

from . import main

sys.exit(main())
