"""The README's benchmark tables are the ones `scripts/readme_tables.py` makes from the JSONs in `benchmarks/`: a
benchmark re-run without regenerating the README (or a figure edited by hand) fails here."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "readme_tables.py"


def _check(readme: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--check", str(readme)], cwd=ROOT, capture_output=True,
                          text=True)


def test_readme_tables_match_the_benchmark_json():
    r = _check(ROOT / "README.md")
    assert r.returncode == 0, r.stdout + r.stderr


def test_a_figure_edited_by_hand_or_a_missing_table_is_found(tmp_path):
    text = (ROOT / "README.md").read_text()
    start = text.index("<!-- table:grid -->")
    row = text.index("| cells ok |", start)
    edited = tmp_path / "README.md"
    edited.write_text(text[:row] + "| cells ok | 1 |" + text[row + len("| cells ok |"):])
    r = _check(edited)
    assert r.returncode == 1 and "'grid'" in r.stdout, r.stdout
    edited.write_text(text.replace("<!-- table:grid -->", "<!-- (removed) -->"))
    r = _check(edited)
    assert r.returncode == 1 and "without a block ['grid']" in r.stdout, r.stdout
