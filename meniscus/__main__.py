"""`python -m meniscus`: the command line, as `meniscus`."""

from meniscus.cli import app

if __name__ == "__main__":  # imported (by a walk over the package's modules), it does nothing
    app(prog_name="meniscus")
