"""Every physics check and study imports: they run rarely (make validate, make studies), so a
change to the package that breaks one would otherwise be found only when it is next run."""

import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(f"validation.{kind}.{p.stem}" for kind in ("checks", "studies")
                 for p in (ROOT / "validation" / kind).glob("*.py") if not p.name.startswith("_"))


def test_the_checks_and_studies_are_found():
    assert "validation.checks.rayleigh" in MODULES and "validation.studies.shear_rigidity" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_each_check_and_study_imports(name):
    importlib.import_module(name)
