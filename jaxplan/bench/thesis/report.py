"""The thesis benchmark's outputs beside the JSON: the planning-time box plot (like thesis Fig 5.2) and the
Markdown table (like thesis Table 5.1) with the command that reproduces them."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from jaxplan.bench.thesis.configs import THESIS_ROW


def figure(fig: dict, path: Path, title: str) -> None:
    """Box plot of the planning times of successful plans per configuration, log axis (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(fig["configs"])
    data = [np.asarray(fig["configs"][n]["times_s"], float) * 1e3 for n in names]
    labels = [textwrap.fill(n.replace("_", " "), 16) + f"\n{fig['configs'][n]['successes']}/{fig['configs'][n]['trials']}"
              for n in names]
    f, ax = plt.subplots(figsize=(11, 5))
    pos = [i + 1 for i, d in enumerate(data) if len(d)]
    if pos:
        ax.boxplot([d for d in data if len(d)], positions=pos, widths=0.5, showfliers=True)
    for i, d in enumerate(data):
        if not len(d):
            ax.text(i + 1, 0.5, "no success", ha="center", va="center", rotation=90, transform=ax.get_xaxis_transform(),
                    color="0.4")
    ax.set_xticks(range(1, len(names) + 1), labels, fontsize=8)
    ax.set_xlim(0.4, len(names) + 0.6)
    ax.set_yscale("log")
    ax.set_ylabel("planning time of successful plans [ms]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    f.tight_layout()
    f.savefig(path, dpi=120)
    plt.close(f)


def _fmt(x, scale=1.0, nd=1):
    return "–" if x is None else f"{x * scale:.{nd}f}"


def table(fig: dict, command: str, multi: bool) -> str:
    """The Markdown table, one row per configuration, the thesis' successes beside ours (single case)."""
    head = ("| configuration | ours successes/trials | thesis successes/50 | time p50 [ms] | time IQR [ms] "
            "| path length [rad] | max tilt [deg] | tilt ≤ 1° |")
    rows = [head, "|" + "---|" * 8]
    for name, c in fig["configs"].items():
        thesis = "–" if multi else str(THESIS_ROW.get(name, "–"))
        iqr = "–" if c["time_p25_s"] is None else f"{c['time_p25_s'] * 1e3:.1f}–{c['time_p75_s'] * 1e3:.1f}"
        ok = "–" if c["tilt_ok"] is None else ("yes" if c["tilt_ok"] else f"no ({c['paths_tilt_ok']}/{c['successes']} paths)")
        rows.append(f"| `{name}` | {c['successes']}/{c['trials']} | {thesis} | {_fmt(c['time_p50_s'], 1e3)} | {iqr} "
                    f"| {_fmt(c['path_length_p50'], nd=2)} | {_fmt(c['max_tilt_deg'], nd=2)} | {ok} |")
    rows.append("")
    rows.append(f"Reproduce: `{command}`")
    return "\n".join(rows) + "\n"


def command(args, multi: bool, json_arg) -> str:
    """The command line that reproduces a run (``json_arg``: the ``--json`` the user gave)."""
    cmd = "python scripts/benchmark.py thesis"
    cmd += f" --targets {args.targets} --obstacles {args.obstacles}" if multi else f" --trials {args.trials}"
    cmd += f" --seed {args.seed}"
    if json_arg is not None:
        cmd += f" --json {json_arg}"
    return cmd


__all__ = ["command", "figure", "table"]
