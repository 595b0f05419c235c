"""``python -m pbrl_bench``: the command line."""

import sys

from pbrl_bench.run.cli import main

sys.exit(main())
