"""``python -m uavplan``: the command line."""

from uavplan.cli import run

run()
