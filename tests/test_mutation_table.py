"""`scripts/mutation_check.py`'s table follows the code: every guard it names is still marked, every weakening it
spells out is still on its guard line, and every mutant changes its line (a stale entry stopped `make mutation`
before it ran a mutant, unseen by the tests)."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("mutation_check", ROOT / "scripts" / "mutation_check.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # (its dataclasses look their module up)
    spec.loader.exec_module(mod)
    return mod


def test_every_mutant_of_the_table_applies_to_its_guard_line():
    mc = _script()
    found = mc.mutants(ROOT / "jaxplan")  # raises SystemExit on a stale entry
    assert len(found) >= len(mc.guards(ROOT / "jaxplan")) >= 20
    assert all(m.new.strip() != m.old.strip() for m in found)
    named = {m.guard for m in found}
    assert set(mc.MUTANTS) <= named
