"""`python -m monopod.reproduce [fig ...]`: run reproductions (all when none named)."""
import sys

from monopod.reproduce.runner import run

run(sys.argv[1:])
