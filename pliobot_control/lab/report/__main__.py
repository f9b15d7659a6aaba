"""`python -m pliobot_control.lab.report --out DIR`: the same as `pliobot-report`."""

import sys

from pliobot_control.lab.report.cli import main

if __name__ == "__main__":
    sys.exit(main())
