"""Mutation check of the safety guards: every ``# guard:`` line of the package is deleted or weakened in turn,
and the guard tests (tests/test_guards.py) must fail for every such mutant.

    python scripts/mutation_check.py --json benchmarks/mutation.json [--workers 2] [--tests tests/test_guards.py]

A mutant is the package copied to a temporary directory with one line changed (found by its ``# guard:``
marker, so the check follows the code as it moves); the tests run against it with ``PYTHONPATH`` pointing
there. Default mutation: a statement is replaced by ``pass``; ``if`` guards that reject bad input get
``if False:``. Guards whose deletion would not even run (an assignment other code reads) or that accept
rather than reject have their weakening spelled out in `MUTANTS`. A mutant that cannot be imported is an
error of this table, not a kill. JSON: ``mutants``, ``killed``, ``survived`` (file, line, guard, mutation).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MARK = re.compile(r"#\s*guard:\s*(.+?)\s*$")

MUTANTS: dict[str, list[tuple[str, str]]] = {
    # name: (text on the guard line, replacement) — each pair is one mutant.
    "robot spheres vs scene, with the margin": [("r[mv] + margin)", "r[mv])"),
                                                 ("scene_hits_soa(scene, x[mv], y[mv], z[mv], r[mv] + margin)",
                                                  "jnp.zeros(x.shape[1:], bool)")],
    "joint limits and restrictions": [("jnp.all((q >= lo[:, None]) & (q <= hi[:, None]), axis=0)", "True")],
    "restrictions (lower)": [("robot.restrict_lower if", "robot.lower if")],
    "restrictions (upper)": [("robot.restrict_upper if", "robot.upper if")],
    "dense sampling": [("(paths, lengths, *samp)", "(paths, lengths, 20 * samp[0])")],
    "broad phase": [("self._pad)", "self._pad) & False")],
    "coarse-to-fine sweep": [("near, sweep=sweep,", "near, sweep=None,")],
    "stored-path re-check, short and direct motion checks": [("self._check_ranked(paths, attached, ranked)",
                                                              "(np.ones(len(paths), bool),) * 2")],
    "planned path re-validation": [("if path_valid(best, is_valid, config.resolution):", "if True:")],
    "verification": [("a_ok & r_ok & ends", "True")],
    "exact fallback re-check": [("self.valid(dense, scene, attached).all()", "True")],
    "exact fallback self-collision": [("self_collision=overlap)", "self_collision=False)")],
    "blend re-check": [("self._check(flat, attached) if flat else", "np.ones(len(flat), bool) if True else")],
}


@dataclasses.dataclass
class Mutant:
    file: str
    line: int
    guard: str
    old: str
    new: str

    def describe(self) -> str:
        return f"{self.file}:{self.line} [{self.guard}] {self.old.strip()!r} -> {self.new.strip()!r}"


def guards(package: Path) -> list[tuple[Path, int, str, str]]:
    """(file, line number, guard name, line text) of every marked line."""
    out = []
    for p in sorted(package.rglob("*.py")):
        for i, text in enumerate(p.read_text().splitlines(), 1):
            m = MARK.search(text)
            if m and not text.lstrip().startswith("#") and '"""' not in text:
                out.append((p, i, m.group(1), text))
    return out


def mutants(package: Path) -> list[Mutant]:
    found = guards(package)
    names = {g for _, _, g, _ in found}
    unknown = sorted(set(MUTANTS) - names)
    if unknown:
        raise SystemExit(f"error: MUTANTS names guards that no line carries any more: {unknown}")
    out = []
    for p, i, name, text in found:
        code = text.split("#", 1)[0].rstrip()
        rel = str(p.relative_to(package.parent))
        if name in MUTANTS:
            for old, new in MUTANTS[name]:
                if old not in code:
                    raise SystemExit(f"error: guard {name!r} at {rel}:{i}: {old!r} is not on the line")
                out.append(Mutant(rel, i, name, code, code.replace(old, new, 1)))
        elif code.lstrip().startswith("if "):
            indent = code[: len(code) - len(code.lstrip())]
            out.append(Mutant(rel, i, name, code, f"{indent}if False:"))
        else:
            indent = code[: len(code) - len(code.lstrip())]
            out.append(Mutant(rel, i, name, code, f"{indent}pass"))
    return out


def run_one(m: Mutant | None, tests: list[str], timeout: float) -> dict:
    """Run the tests against the package with mutant ``m`` applied (None: unmutated)."""
    with tempfile.TemporaryDirectory(prefix="jaxplan-mutant-") as d:
        shutil.copytree(ROOT / "jaxplan", Path(d) / "jaxplan", ignore=shutil.ignore_patterns("__pycache__"))
        if m is not None:
            f = Path(d) / m.file
            lines = f.read_text().splitlines(keepends=True)
            lines[m.line - 1] = m.new + "\n"
            f.write_text("".join(lines))
        env = dict(os.environ, PYTHONPATH=d, JAXPLAN_ROBOTS=str(ROOT / "robots"),
                   JAX_COMPILATION_CACHE_DIR=os.environ.get("JAX_COMPILATION_CACHE_DIR", str(ROOT / ".jax_cache")))
        probe = subprocess.run([sys.executable, "-c", "import jaxplan, jaxplan.grid, jaxplan.pick, jaxplan.planning.ompl; "
                                "print(jaxplan.__file__)"], env=env, capture_output=True, text=True, cwd=d)
        if probe.returncode == 0 and not probe.stdout.strip().startswith(d):
            raise RuntimeError(f"the mutant is not what gets imported: {probe.stdout.strip()}")
        if probe.returncode != 0:
            return {"status": "broken", "detail": probe.stderr.strip().splitlines()[-1:]}
        t = time.perf_counter()
        try:
            # cwd = the copy: `python -m` puts the working directory first on sys.path, so the mutant is imported.
            r = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--rootdir",
                                str(ROOT), *[str(ROOT / t) for t in tests]],
                               env=env, capture_output=True, text=True, cwd=d, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"status": "timeout", "seconds": timeout}
        tail = [ln for ln in r.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))][:1]
        return {"status": "killed" if r.returncode != 0 else "survived", "seconds": time.perf_counter() - t,
                "by": tail[0] if tail else "", "summary": (r.stdout.strip().splitlines() or [""])[-1]}


@dataclasses.dataclass
class Args:
    json: Path | None = None
    """Where to write the result."""
    workers: int = 2
    """Mutants run at once."""
    tests: tuple[str, ...] = ("tests/test_guards.py", "tests/test_planning_ompl.py")
    """The fast tests every mutant must fail."""
    timeout: float = 900.0
    """Seconds per mutant."""


def main(args: Args) -> int:
    t0 = time.perf_counter()
    ms = mutants(ROOT / "jaxplan")
    print(f"{len(ms)} mutants of {len({(m.file, m.line) for m in ms})} guard lines; baseline first")
    base = run_one(None, list(args.tests), args.timeout)
    if base["status"] != "survived":
        print(f"error: the unmutated package fails the guard tests: {base}", file=sys.stderr)
        return 2
    results = []
    with cf.ThreadPoolExecutor(max_workers=max(1, args.workers)) as ex:
        futs = {ex.submit(run_one, m, list(args.tests), args.timeout): m for m in ms}
        for f in cf.as_completed(futs):
            m, r = futs[f], f.result()
            results.append((m, r))
            print(f"{r['status']:9s} {r.get('seconds', 0):6.1f}s {m.describe()}  {r.get('by', '')}", flush=True)
    results.sort(key=lambda mr: (mr[0].file, mr[0].line))
    survived = [m for m, r in results if r["status"] != "killed"]
    from jaxplan.bench.common import commit

    dirty = subprocess.run(["git", "status", "--porcelain", "--", "jaxplan", "tests"], cwd=ROOT, capture_output=True,
                           text=True).stdout.strip()
    out = {
        "commit": commit() + ("+changes" if dirty else ""),  # the mutants are of the working tree
        "mutants": len(results),
        "killed": sum(r["status"] == "killed" for _, r in results),
        "survived": len(survived),
        "survivors": [{"file": m.file, "line": m.line, "guard": m.guard, "mutation": m.new.strip(),
                       "status": r["status"]} for m, r in results if r["status"] != "killed"],
        "guards": sorted({m.guard for m in ms}),
        "tests": list(args.tests),
        "wall_s": time.perf_counter() - t0,
        "details": [{"file": m.file, "line": m.line, "guard": m.guard, "mutation": m.new.strip(), **r}
                    for m, r in results],
    }
    print(f"mutants {out['mutants']}, killed {out['killed']}, survived {out['survived']} ({out['wall_s']:.0f} s)")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps(out, indent=1))
        tmp.replace(args.json)
    return 0 if not survived else 1


if __name__ == "__main__":
    import tyro

    sys.exit(main(tyro.cli(Args)))
