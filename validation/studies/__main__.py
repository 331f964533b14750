"""List the studies: parameter scans and explorations, kept runnable but not asserted.

Each study is run on its own (most take arguments, some an hour or a prior run's folder); this
prints each one's subject and how to run it, from its docstring.
Run: python -m validation.studies
"""

from __future__ import annotations

import ast
from pathlib import Path


def main() -> None:
    for path in sorted(Path(__file__).parent.glob("*.py")):
        if path.name.startswith("_"):
            continue
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        run = next((line.strip() for line in doc.splitlines() if "python -m validation.studies." in line), "")
        print(f"{path.stem}: {doc.splitlines()[0] if doc else ''}\n    {run[run.index('python'):] if run else ''}")


if __name__ == "__main__":
    main()
