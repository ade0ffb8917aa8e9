"""`python -m monopod.cli`: the `monopod` command."""
import sys

from monopod.cli import main

sys.exit(main())
