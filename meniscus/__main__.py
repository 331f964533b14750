"""`python -m meniscus`: the command line, as `meniscus`."""

from meniscus.cli import app

app(prog_name="meniscus")
