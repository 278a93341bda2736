"""`python -m ftlog`: the same command line as `ftlog`."""

from ftlog.cli import run

run()
