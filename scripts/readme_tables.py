"""The README's benchmark tables, made from the JSON files in benchmarks/ (no figure is typed by hand).

    python scripts/readme_tables.py                     # print them
    python scripts/readme_tables.py --update README.md  # rewrite the <!-- table:NAME --> blocks
    python scripts/readme_tables.py --check README.md   # exit 1 if a block is stale or missing (tests do this)
"""

from __future__ import annotations

import json
from pathlib import Path

B = Path(__file__).resolve().parent.parent / "benchmarks"


def _load(name: str) -> dict | None:
    p = B / f"{name}.json"
    return json.loads(p.read_text()) if p.is_file() else None


def _m(x: float) -> str:
    return f"{x / 1e6:.2f} M" if x >= 1e6 else f"{x / 1e3:.0f} k" if x >= 1e3 else f"{x:.3g}"


def kinematics(d: dict) -> str:
    mark = lambda ok: "yes" if ok else "**no**"  # noqa: E731
    rows = [
        ("FK per s (`(B,6)` in, `(B,4,4)` out)", _m(d["fk_per_s"]), _m(d["fk_per_s_fanuc"]), "≥ 5 M", mark(d["fk_per_s"] >= 5e6)),
        ("pytorch-kinematics FK per s", _m(d["fk_per_s_pytorch_kinematics"]), _m(d["fk_per_s_pytorch_kinematics_fanuc"]), "", ""),
        ("FK ratio vs pytorch-kinematics", f"{d['fk_ratio_vs_pytorch_kinematics']:.1f}×",
         f"{d['fk_per_s_fanuc'] / d['fk_per_s_pytorch_kinematics_fanuc']:.1f}×", "≥ 10×", mark(d["fk_ratio_vs_pytorch_kinematics"] >= 10)),
        ("collision per s (FK + spheres vs 20 rotated boxes + self)", _m(d["collision_per_s"]), _m(d["collision_per_s_fanuc"]), "≥ 1 M",
         mark(d["collision_per_s"] >= 1e6)),
        ("analytic IK per s (8 branches, limits, unwrapping)", _m(d["ik_analytic_per_s"]), _m(d["ik_analytic_per_s_fanuc"]), "≥ 1 M",
         mark(d["ik_analytic_per_s"] >= 1e6)),
        ("py-opw-kinematics per s (same FANUC poses, 1 thread)", "–", _m(d.get("ik_analytic_per_s_py_opw", float("nan"))), "", ""),
        ("analytic IK ratio vs py-opw-kinematics", "–", f"{d.get('ik_ratio_vs_py_opw', float('nan')):.1f}×", "≥ 5×",
         mark(d.get("ik_ratio_vs_py_opw", 0) >= 5)),
        ("numeric DLS IK per s (1,000 poses)", f"{_m(d['ik_numeric_per_s'])} ({d['ik_numeric_converged']:.0%} conv.)",
         f"{_m(d['ik_numeric_per_s_fanuc'])} ({d['ik_numeric_converged_fanuc']:.0%})", "≥ 10 k", mark(d["ik_numeric_per_s"] >= 1e4)),
        ("cold start (load + first FK compile)", f"{d['cold_start_s']:.2f} s", "", "", ""),
    ]
    out = ["| figure | UR10 | FANUC /20M | target | met (UR10) |", "|---|---|---|---|---|"]
    out += [f"| {' | '.join(r)} |" for r in rows]
    return "\n".join(out) + f"\n\n({d['machine']['cpu']}, {d['machine']['cores']} cores, jax {d['machine']['jax']}, commit {d['commit']})"


def grid(d: dict) -> str:
    p = d["phases_s"]
    rows = [
        ("cells total / IK-reachable", f"{d['cells_total']} / {d['cells_ik_reachable']}", ""),
        ("cells ok", str(d["cells_ok"]), "≥ 2,600"),
        ("statuses", ", ".join(f"{k} {v}" for k, v in d["counts"].items()), ""),
        ("wall_s (whole grid, 2 workers, incl. verification and save; first run, everything compiled; median)",
         f"{d['wall_s']:.1f} s" + (f" ({_runs(d, 'wall_s_runs')[2:]})" if "wall_s_runs" in d else ""), "≤ 60 s"),
        ("wall_s_warm_cache (a rerun: compiled code from the persistent compilation cache)",
         f"{d['wall_s_warm_cache']:.1f} s" if "wall_s_warm_cache" in d else "–", ""),
        ("phases", f"IK {p['ik_s']:.1f} s, batch {p['batch_s']:.1f} s, OMPL {p['ompl_s']:.1f} s ({p['ompl_jobs']} jobs"
         + (f"; {p['neighbour_reused']} motions served by neighbours" if "neighbour_reused" in p else "")
         + f"), verify {p['verify_s']:.1f} s", ""),
        ("wall_s_ompl_only (each cell by OMPL as the thesis did; 20-cell sample extrapolated)",
         f"{d['wall_s_ompl_only']:.0f} s (median cell {d['ompl_only_median_cell_s']:.2f} s)", ""),
        ("speed-up vs OMPL only", f"{d['speedup_vs_ompl_only']:.0f}×", "≥ 20×"),
        ("max_tilt_deg over every stored state (dense)", f"{d['max_tilt_deg']:.3f}°", "≤ 1°"),
        ("revalidate_s (every stored trajectory vs 20 new boxes)", f"{d['revalidate_s']:.2f} s "
         f"({d['revalidate_cells_still_ok']} cells still ok; full verify {d.get('verify_full_s', float('nan')):.2f} s)", "≤ 1 s"),
        ("CellGrid.load", f"{d['load_s'] * 1e3:.0f} ms", "≤ 100 ms"),
    ]
    out = ["| figure | value | target |", "|---|---|---|"] + [f"| {' | '.join(r)} |" for r in rows]
    return "\n".join(out)


ROBOTS = (("ur10", "UR10"), ("fanuc_m20ia20m", "FANUC /20M"), ("xarm6", "xArm6"))


def _per_robot(name: str) -> list[tuple[str, dict]]:
    """``benchmarks/NAME.json`` (the UR10) and ``NAME_<robot>.json`` for the other robots, as (label, figures)."""
    out = []
    for robot, label in ROBOTS:
        d = _load(name if robot == "ur10" else f"{name}_{robot}")
        if d is not None and d.get("robot", robot) in (robot, None):
            out.append((label, d))
    return out


def _f(x, fmt: str) -> str:
    return "–" if x is None or (isinstance(x, float) and x != x) else format(x, fmt)


def _cold(d: dict) -> dict:
    """The cold-start figures of the online run ``d``'s robot (`jaxplan bench coldstart`; KeyError if not run)."""
    for _, c in _per_robot("coldstart"):
        if c["robot"] == d["robot"]:
            return c
    raise KeyError("coldstart")


def online(_: dict) -> str:
    runs = _per_robot("online")
    yes = lambda ok: "yes" if ok else "**no**"  # noqa: E731
    rows = [
        ("queries (random target, 3–8 boxes of 5–25 cm near it, far content of changing size)",
         lambda d: f"{d['queries']} ({d['scene_primitives_min']}–{d['scene_primitives_max']} primitives)", "", None),
        ("success_rate / success_rate_peer (OMPL + coal, every goal branch, 10 s)",
         lambda d: f"{d['success_rate']:.3f} / {d['success_rate_peer']:.3f}", "ours ≥ peer",
         lambda d: d["success_rate"] >= d["success_rate_peer"]),
        ("lost_solvable (the peer solved, we did not)", lambda d: f"{d['lost_solvable']} ({d['lost_solvable_rate']:.1%})",
         "≤ 1 %", lambda d: d["lost_solvable_rate"] <= 0.01),
        ("of those, the peer's path keeps our clearance margin on the meshes",
         lambda d: str(d["lost_solvable_with_margin"]), "", None),
        ("of those, every IK branch of the target comes within the margin on the meshes (no path keeps it)",
         lambda d: str(d["lost_goal_within_margin"]), "", None),
        ("modes", lambda d: ", ".join(f"{k} {v}" for k, v in d["modes"].items()), "", None),
        ("query_p50_ms / p95 (served by a direct or grid motion, end to end)",
         lambda d: f"{_f(d['query_p50_ms'], '.2f')} / {_f(d['query_p95_ms'], '.1f')}", "≤ 1 / ≤ 5",
         lambda d: d["query_p50_ms"] <= 1 and d["query_p95_ms"] <= 5),
        ("of a served query, p50 ms: IK / dense check / blend / time parameterization / the rest (Python between)",
         lambda d: " / ".join(f"{d['served_phase_p50_ms'][k]:.2f}" for k in
                              ("ik", "check", "blend", "time_parameterization", "rest")), "", None),
        ("direct_p50_ms / grid_p50_ms", lambda d: f"{_f(d['direct_p50_ms'], '.1f')} / {_f(d['grid_p50_ms'], '.1f')}", "", None),
        ("repair_p50_ms / full_plan_p50_ms", lambda d: f"{_f(d['repair_p50_ms'], '.0f')} / {_f(d['full_plan_p50_ms'], '.0f')}",
         "", None),
        ("peer_p50_ms / p95", lambda d: f"{_f(d['peer_p50_ms'], '.0f')} / {_f(d['peer_p95_ms'], '.0f')}", "", None),
        ("retract success / p50 ms (object attached)",
         lambda d: f"{d['retract_success_rate']:.3f} / {_f(d['retract_p50_ms'], '.1f')}", "", None),
        ("colliding_returned_exact (coal, real meshes, approach + retract)", lambda d: str(d["colliding_returned_exact"]),
         "0", lambda d: d["colliding_returned_exact"] == 0),
        ("tilt_max_deg (returned approaches)", lambda d: f"{d['tilt_max_deg']:.3f}°", "≤ 1°", lambda d: d["tilt_max_deg"] <= 1),
        ("compiles_after_warmup", lambda d: str(d["compiles_after_warmup"]), "0", lambda d: d["compiles_after_warmup"] == 0),
        ("warm_up_s (first process) / cold_start_s (a later process, launch to first answer; `bench coldstart`)",
         lambda d: f"{d['warm_up_s']:.0f} s / {_cold(d)['cold_start_s']:.1f} s (median of "
                   + " / ".join(f"{x:.1f}" for x in _cold(d)["cold_start_runs_s"]) + f"; commit {_cold(d)['commit']})",
         "– / ≤ 3 s", lambda d: _cold(d)["cold_start_s"] <= 3),
        ("batch: queries per s at N = 256 picks beside the clutter (batched / one by one) → batch_speedup",
         lambda d: f"{d['batch_queries_per_s']:.0f} / {d['sequential_queries_per_s']:.0f} → {d['batch_speedup']:.2f}×",
         "≥ 5×", lambda d: d["batch_speedup"] >= 5),
        ("batch: modes of the 256 / speed-up on the picks grid, direct or repair serve",
         lambda d: ", ".join(f"{k} {v}" for k, v in sorted(d["batch_modes"].items())) +
         f" / {d['batch_speedup_served']:.2f}× ({d['batch_served_n']} picks)", "", None),
        ("batch of 256 targets anywhere in the pick box, some inside the clutter: queries per s → speed-up; modes",
         lambda d: f"{d['batch_any_queries_per_s']:.0f} / {d['sequential_any_queries_per_s']:.0f} → "
                   f"{d['batch_speedup_any_targets']:.2f}×; " +
                   ", ".join(f"{k} {v}" for k, v in sorted(d["batch_modes_any_targets"].items())), "", None),
    ]
    head = "| figure | " + " | ".join(lab for lab, _ in runs) + " | target | met |"
    out = [head, "|---|" + "---|" * len(runs) + "---|---|"]
    for name, fn, target, ok in rows:
        vals, met = [], []
        for _, d in runs:
            try:
                vals.append(fn(d))
                if ok is not None:
                    met.append(yes(ok(d)))
            except KeyError:
                vals.append("–")
        out.append(f"| {name} | " + " | ".join(vals) + f" | {target} | {' / '.join(met)} |")
    where = "; ".join(f"{lab}: {d['machine'].get('cpu', '')}, commit {d['commit']}{_speed(d['machine'])}"
                      for lab, d in runs)
    return "\n".join(out) + (f"\n\n(each benchmark alone on the machine; {where})" if runs else "")


def _speed(m: dict) -> str:
    """The machine's speed before / after the run (`jaxplan.bench.common.speed`), where the benchmark recorded it."""
    if "speed_before" not in m:
        return ""
    b, a = m["speed_before"], m["speed_after"]
    return (f", speed before / after: Python {b['python_ms']:.1f} / {a['python_ms']:.1f} ms, 1,000 JAX calls "
            f"{b['jax_calls_ms']:.1f} / {a['jax_calls_ms']:.1f} ms")


KINDS = ("approach", "retract")  # as stored: the kinds of motion of a grid cell


def _stored(kind: str, what: str):
    """A grid_all cell: the stored motions' figure with the offline shortcuts and, in brackets, without."""
    def cell(d: dict) -> str:
        m = d["stored_motions"]
        if what == "mean":
            return "{:.2f} s ({:.2f} s)".format(*(m[v][kind]["duration_mean_s"] for v in ("shortcut", "as_planned")))
        return "{:.2f} / {:.2f} ({:.2f} / {:.2f})".format(*(m[v][kind][f"ratio_vs_straight_{p}"]
                                                         for v in ("shortcut", "as_planned") for p in ("p50", "p90")))
    return cell


def _runs(d: dict, key: str) -> str:
    """``"; runs a / b / c s"`` for a benchmark that kept its single runs, else nothing."""
    return "; runs " + " / ".join(f"{w:.1f}" for w in d[key]) + " s" if key in d else ""


def grid_all(_: dict) -> str:
    runs = _per_robot("grid")
    rows = [
        ("cells total / IK-reachable / ok", lambda d: f"{d['cells_total']} / {d['cells_ik_reachable']} / {d['cells_ok']}"),
        ("wall_s (whole grid incl. verification and save; first run: empty compilation cache; median of the runs)",
         lambda d: f"{d['wall_s']:.1f} s ({d['workers']} workers" + _runs(d, "wall_s_runs") + ")"),
        ("wall_s_warm_cache (rerun, persistent compilation cache filled; median)",
         lambda d: f"{d['wall_s_warm_cache']:.1f} s" + (f" ({_runs(d, 'wall_s_warm_cache_runs')[2:]})"
                                                       if "wall_s_warm_cache_runs" in d else "")),
        ("phases (IK, batch, OMPL, verify)", lambda d: "{ik_s:.1f} / {batch_s:.1f} / {ompl_s:.1f} ({ompl_jobs} jobs) / {verify_s:.1f} s".format(**d["phases_s"])),
        ("motions served by neighbours (before OMPL)", lambda d: str(d["phases_s"]["neighbour_reused"])),
        ("speed-up vs OMPL only (thesis' way, 20-cell sample)", lambda d: f"{d['speedup_vs_ompl_only']:.0f}×"),
        ("max_tilt_deg over every stored state", lambda d: f"{d['max_tilt_deg']:.3f}°"),
        ("CellGrid.load", lambda d: f"{d['load_s'] * 1e3:.0f} ms"),
        ("offline shortcuts: time, motions shortened (approach / retract)",
         lambda d: f"{d['phases_s']['shortcut_s']:.1f} s, {d['phases_s']['shortcut_approach']} / "
                   f"{d['phases_s']['shortcut_retract']}"),
        *((f"stored {k} motions: estimated duration mean, shortcut (as planned)", _stored(k, "mean")) for k in KINDS),
        *((f"stored {k} motions / straight chart motion between their ends, p50 / p90: shortcut (as planned)",
           _stored(k, "ratio")) for k in KINDS),
    ]
    out = ["| figure | " + " | ".join(lab for lab, _ in runs) + " |", "|---|" + "---|" * len(runs)]
    for name, fn in rows:
        vals = []
        for _, d in runs:
            try:
                vals.append(fn(d))
            except KeyError:
                vals.append("–")
        out.append(f"| {name} | " + " | ".join(vals) + " |")
    return "\n".join(out)


def cycle(_: dict) -> str:
    """One table per robot with a cycle benchmark (`_per_robot`)."""
    return "\n\n".join(_cycle(d) for _, d in _per_robot("cycle"))


def _cycle(d: dict) -> str:
    rows = [("modes", lambda r: ", ".join(f"{k} {v}" for k, v in r["modes"].items()), ""),
            ("served by (segments)", lambda r: ", ".join(f"{k} {v}" for k, v in r.get("served", {}).items()) or "–", ""),
            ("approach_duration_p50_s", lambda r: f"{r['approach_duration_p50_s']:.2f} s", ""),
            ("duration_ratio_vs_straight p50 / p90", lambda r: f"{r['duration_ratio_vs_straight_p50']:.2f} / "
             f"{r['duration_ratio_vs_straight_p90']:.2f}", "≤ 1.2 / ≤ 1.5"),
            ("online_segment p50 / p90 (grid-served)", lambda r: f"{_f(r['online_segment_p50_s'], '.2f')} / "
             f"{_f(r['online_segment_p90_s'], '.2f')} s", "p50 ≤ 0.5 s"),
            ("wrist_turn p50 / max (online segment)", lambda r: f"{_f(r['wrist_turn_p50_deg'], '.1f')}° / "
             f"{_f(r['wrist_turn_max_deg'], '.1f')}°", "≤ 45° + cell offset"),
            ("warp's extra time over its stored approach p50 / p90", lambda r: f"{_f(r.get('warp_extra_p50_s'), '.2f')} / "
             f"{_f(r.get('warp_extra_p90_s'), '.2f')} s", ""),
            ("relative error of the predicted duration, p50", lambda r: f"{_f(r['predicted_error_p50'], '.1%')}", "")]
    out = [f"{d['targets']} random targets, empty scene, {d['robot']}; straight reference p50 "
           f"{d['straight_duration_p50_s']:.2f} s.", "",
           "| figure | default (all options) | grid only (`shortcut=False`): warped or stored + short | grid, stored + "
           "short only (`warp=False`), corners blended | the same stopping at corners (`blend=0`) | target |",
           "|---|---|---|---|---|---|"]
    for name, fn, target in rows:
        cols = [fn(d[k]) if k in d else "–" for k in ("default", "grid_only", "grid_stored", "grid_only_stop")]
        out.append(f"| {name} | {' | '.join(cols)} | {target} |")
    c = d.get("clutter")
    if c and c["problems"]:
        out += ["", f"In clutter ({c['problems']} of the online benchmark's problems; the peer is plain OMPL + coal, 10 s, "
                "its simplified path timed by the same parameterization):", "",
                "| figure | value |", "|---|---|",
                f"| solved by both / only ours / only the peer | {c['both_solved']} / {c['only_ours']} / {c['only_peer']} |",
                f"| approach duration p50: ours / peer's | {_f(c['approach_duration_p50_s'], '.2f')} s / "
                f"{_f(c['peer_duration_p50_s'], '.2f')} s |",
                f"| duration_ratio_vs_peer p50 / p90 (ours / peer's, both solved) | "
                f"{_f(c['duration_ratio_vs_peer_p50'], '.2f')} / {_f(c['duration_ratio_vs_peer_p90'], '.2f')} |"]
    return "\n".join(out)


def gripper(d: dict) -> str:
    g, o = d["grid"], d["online"]
    rows = [
        ("collision spheres", str(d["spheres"]["with"]), str(d["spheres"]["without"])),
        ("grid: cells total / IK-reachable / ok", *(f"{g[k]['cells_total']} / {g[k]['cells_ik_reachable']} / "
                                                   f"{g[k]['cells_ok']}" for k in ("with", "without"))),
        (f"online success_rate ({o['queries']} cluttered problems, TCP targets)",
         *(f"{o[k]['success_rate']:.3f}" for k in ("with", "without"))),
        ("returned approaches colliding on the real meshes with the gripper mounted (coal)",
         *(str(o[k]["colliding_exact_gripper_on"]) for k in ("with", "without"))),
        ("query_p50_ms (first calls compile: not a latency figure)",
         *(f"{o[k]['query_p50_ms']:.0f}" for k in ("with", "without"))),
    ]
    out = [f"{d['robot']} with `{d['end_effector']}` (TCP {d['tcp_offset_m'] * 100:.1f} cm from the flange). "
           "Without: the bare flange model, planning to the flange pose that puts the TCP on the target.", "",
           "| figure | gripper modelled | without the gripper |", "|---|---|---|"]
    out += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return "\n".join(out)


def mutation(d: dict) -> str:
    at = f" (commit {d['commit']})" if d.get("commit") else ""
    out = [f"{d['mutants']} mutants of the marked guard lines{at}, {d['killed']} killed, {d['survived']} survived, "
           f"{d['wall_s'] / 60:.0f} min with 2 workers (tests: {', '.join(d['tests'])}).", "",
           "| guard | file:line | mutation | killed by |", "|---|---|---|---|"]
    for r in d["details"]:
        by = r.get("by", r["status"]).replace("FAILED ", "").split("::")[-1].split(" ")[0]
        mut = r["mutation"].strip()[:60].replace("|", "\\|")  # a pipe would end the table cell
        out.append(f"| {r['guard']} | `{r['file']}:{r['line']}` | `{mut}` | "
                   f"{by if r['status'] == 'killed' else '**' + r['status'] + '**'} |")
    return "\n".join(out)


def cell(_: dict) -> str:
    out = []
    for robot, label in ROBOTS:
        d = _load(f"cell_{robot}")
        if d is None:
            continue
        out += [f"**{d['cell']}** ({label})", "", "| task | cells total / ok (of those still ok when re-validated "
                "against the cell) | wall_s (1 worker) | max_tilt_deg | ok when computed without the fixed environment / "
                "of those the real cell rejects (`ok_if_env_ignored`) |", "|---|---|---|---|---|"]
        for name, t in d["tasks"].items():
            own = f" ({t['cells_ok_revalidated']})" if "cells_ok_revalidated" in t else ""
            out.append(f"| {name} | {t['cells_total']} / {t['cells_ok']}{own} | {t['wall_s']:.1f} s | "
                       f"{t['max_tilt_deg']:.3f}° | {t['cells_ok_env_ignored']} / {t['ok_if_env_ignored']} |")
        on = d["online"]
        out += ["", f"Online: {on['queries']} random targets in the task regions with 2–5 extra boxes: success_rate "
                f"{on['success_rate']:.3f}, query_p50_ms {_f(on['query_p50_ms'], '.1f')} (direct or grid), modes "
                + ", ".join(f"{k} {v}" for k, v in on["modes"].items())
                + (f"; returned approaches colliding on the real meshes (coal): {on['colliding_exact']}"
                   if "colliding_exact" in on else "") + "."]
        for m in (m for m in d.get("meshes", []) if m["within_margin"] > 0):  # tasks that come near the mesh
            out.append(f"Mesh `{m['mesh']}` ({m['configs']} configurations near task {m['task']}): {m['within_margin']} "
                       f"within the margin by coal, {m['within_margin_called_free']} of them called free by the batched "
                       f"checker (must be 0); false-hit rate {m['false_hit_rate']:.1%} of the clear ones.")
        out.append("")
    return "\n".join(out).strip()


def scaling(d: dict) -> str:
    if "core_efficiency_2" not in d and "task_cores_ray_1" in d:  # figures from before the key: the same formula
        from jaxplan.bench.scaling import core_efficiency

        d = {**d, "core_efficiency_2": core_efficiency(d)}
    keys = ["density", "cells_total", "tiles", "wall_s_local", "wall_s_tiles_local", "tiled_speedup_local",
            "wall_s_ray_1", "wall_s_ray_2", "ray_overhead", "efficiency_2", "core_efficiency_2", "fill_in_efficiency_2",
            "serial_s", "startup_s", "task_s_sum_ray_1", "task_s_sum_ray_2", "task_s_max_ray_2", "task_cores_ray_1",
            "task_cores_ray_2", "ompl_jobs", "ompl_jobs_untiled", "contention", "contention_with_first_tiles",
            "contention_excluded_tiles", "efficiency_bound_2", "cpu_pair_slowdown", "memory_pair_slowdown",
            "model_error", "rounds", "order", "commit", "figures_commit"]
    label = {"commit": "commit (measured)", "figures_commit": "figures derived by (`--figures-from`)"}
    out = ["| figure | value |", "|---|---|"] + [
        f"| {label.get(k, k)} | {d[k]:.3g} |" if isinstance(d[k], float) else
        f"| {label.get(k, k)} | {', '.join(map(str, d[k])) if isinstance(d[k], list) else d[k]} |"
        for k in keys if k in d]
    if "counts_untiled" in d:
        ok, ok1 = d["counts"]["ok"], d["counts_untiled"]["ok"]
        out.append(f"| cells ok, tiled / untiled | {ok} / {ok1} |")
        what = "every round's tiled grid vs the first" if "rounds" in d else "Ray runs vs the tiled pool run"
        out.append(f"| grids identical ({what}) | "
                   f"{', '.join(f'{k}: {v}' for k, v in d['grids_identical'].items())} |")
    ex = d.get("extrapolation", {})
    err = d.get("model_error")
    if err is None and "check_2_cores_s" in ex:  # figures from before the key: the same formula
        err = abs(ex["check_2_cores_s"] - d["wall_s_ray_2"]) / d["wall_s_ray_2"]
    if err is not None and "model_error" not in d:
        out.append(f"| model_error (from the extrapolation's 2-core check) | {err:.3g} |")
    if ex and (err is None or err > 0.15):
        out += ["", f"Extrapolation not quoted: its 2-core estimate ({ex.get('check_2_cores_s', float('nan')):.1f} s) "
                f"misses the measured 2-worker run ({d['wall_s_ray_2']:.1f} s) by "
                f"{'?' if err is None else format(err, '.0%')} (model_error > 15 %)."]
    elif ex:
        out.append("")
        out.append(f"Extrapolation ({ex.get('method', '')}): " +
                   ", ".join(f"{n} machines {v:.1f} s" for n, v in ex.get("wall_s_by_machines", {}).items()))
    return "\n".join(out)


def timing(d: dict) -> str:
    u, f = d["ur10"], d["fanuc_m20ia20m"]
    r3 = lambda k: (f"{u[k]:.3f}", f"{f[k]:.3f}")  # noqa: E731
    ms = lambda k: (f"{u[k]:.2f}", f"{f[k]:.2f}")  # noqa: E731
    rows = [
        ("paths (pick + OMPL-like multi-corner)", f"{u['paths']}", f"{f['paths']}"),
        ("traj_duration_ratio (ours, stops at sharp corners / toppra)", *r3("traj_duration_ratio")),
        ("traj_duration_ratio_blend (ours with blends / toppra)", *r3("traj_duration_ratio_blend")),
        ("ours / toppra on the same blended path", *r3("traj_duration_ratio_blend_vs_toppra_same_path")),
        ("blended / unblended duration", *r3("blend_over_unblended")),
        ("compute_ms_ours", *ms("compute_ms_ours")),
        ("compute_ms_blend (blend + timing; + window re-check)",
         f"{u['compute_ms_blend']:.2f} (+{u['recheck_ms_windows']:.2f})", f"{f['compute_ms_blend']:.2f} (+{f['recheck_ms_windows']:.2f})"),
        ("compute_ms_toppra", *ms("compute_ms_toppra")),
        ("max_deviation_rad (guaranteed; requested)", f"{u['max_deviation_rad']:.4f} ({u['requested_deviation_rad']:g})",
         f"{f['max_deviation_rad']:.4f} ({f['requested_deviation_rad']:g})"),
        ("blends accepted by the collision + tilt re-check (max tilt)", f"{u['blend_accepted']:.0%} ({u['blend_max_tilt_deg']:.3f}°)",
         f"{f['blend_accepted']:.0%} ({f['blend_max_tilt_deg']:.3f}°)"),
        ("toppra spline: deviation from the polyline, median / max [rad]",
         f"{u['toppra_spline_deviation_rad_median']:.3f} / {u['toppra_spline_deviation_rad_max']:.3f}",
         f"{f['toppra_spline_deviation_rad_median']:.4f} / {f['toppra_spline_deviation_rad_max']:.4f}"),
        ("toppra output: worst limit ratio between its grid points (ours)",
         f"{u['toppra_max_limit_ratio']:.3f} ({u['ours_max_limit_ratio']:.3f})", f"{f['toppra_max_limit_ratio']:.3f} ({f['ours_max_limit_ratio']:.3f})"),
        (f"jerk ({u['jerk_limit_assumed']}): jerk-limited / unlimited, raw; blended", f"{u['jerk_over_nojerk']:.3f}; {u['jerk_blend_over_nojerk']:.3f}",
         f"{f['jerk_over_nojerk']:.3f}; {f['jerk_blend_over_nojerk']:.3f}"),
        ("jerk, straight segments: ours / Ruckig (median, max)", f"{u['jerk_duration_ratio_vs_ruckig']:.3f}, {u['jerk_duration_ratio_vs_ruckig_max']:.3f}",
         f"{f['jerk_duration_ratio_vs_ruckig']:.3f}, {f['jerk_duration_ratio_vs_ruckig_max']:.3f}"),
        ("compute_ms jerk (path; straight) / Ruckig", f"{u['compute_ms_jerk']:.1f}; {u['compute_ms_jerk_straight']:.1f} / {u['compute_ms_ruckig']:.3f}",
         f"{f['compute_ms_jerk']:.1f}; {f['compute_ms_jerk_straight']:.1f} / {f['compute_ms_ruckig']:.3f}"),
    ]
    out = ["| figure | UR10 | FANUC /20M |", "|---|---|---|"] + [f"| {' | '.join(r)} |" for r in rows]
    sweep = " · ".join(
        f"δ {k}: UR10 {u['blend_sweep'][k]['blend_over_unblended']:.3f} ({u['blend_sweep'][k]['accepted']:.0%}), "
        f"FANUC {f['blend_sweep'][k]['blend_over_unblended']:.3f} ({f['blend_sweep'][k]['accepted']:.0%})"
        for k in u.get("blend_sweep", {}))
    if sweep:
        out += ["", f"Blend deviation sweep, blended / unblended duration (accepted): {sweep}"]
    dec = d["decision"]
    out += ["", f"Decision: offline {dec['winner_offline']}, online {dec['winner_online']} — {dec['why']}.",
            "", f"(toppra {d['versions']['toppra']}, ruckig {d['versions']['ruckig']}, commit {d['commit']})"]
    return "\n".join(out)


def density(d: dict) -> str:
    out = ["| poses | step xy / z, yaws | cells ok | wall_s | IK / batch / OMPL / verify [s] | OMPL jobs | served by "
           "neighbours | size on disk | load |", "|---|---|---|---|---|---|---|---|---|"]
    for r in d["scaling_curve"]:
        out.append(f"| {r['poses']:,} | {r['step_xy'] * 100:g} / {r['step_z'] * 100:g} cm, {r['yaws']} | {r['cells_ok']:,} "
                   f"| {r['wall_s']:.1f} s | {r['ik_s']:.1f} / {r['batch_s']:.1f} / {r['ompl_s']:.1f} / {r['verify_s']:.1f} "
                   f"| {r['ompl_jobs']} | {r['neighbour_reused']} | {r['size_mb']:.1f} MB | {r['load_s'] * 1e3:.0f} ms |")
    rows = [("dense_wall_s", f"{d['dense_wall_s']:.0f} s", "≤ 600 s"), ("dense_size_mb", f"{d['dense_size_mb']:.1f} MB", "≤ 100 MB"),
            ("dense_load_s", f"{d['dense_load_s']:.2f} s", "≤ 1 s")]
    if "hit_rate_dense" in d:
        rows += [("hit_rate_default / hit_rate_dense (grid part alone, " + f"{d['hit_problems']} cluttered problems)",
                  f"{d['hit_rate_default']:.3f} / {d['hit_rate_dense']:.3f}", "dense ≥ default"),
                 ("grid-served query p50, default / dense", f"{_f(d['grid_p50_ms_default'], '.1f')} / "
                  f"{_f(d['grid_p50_ms_dense'], '.1f')} ms", "independent of the grid's size")]
    out += ["", "| figure (densest grid) | value | target |", "|---|---|---|"] + [f"| {' | '.join(r)} |" for r in rows]
    return "\n".join(out) + f"\n\n({d['robot']}, {d['workers']} workers, commit {d['commit']})"


def simplify(_: dict) -> str:
    """Our batched shortcutting vs OMPL's simplifyMax on the same raw RRTConnect paths, one column per robot."""
    runs = _per_robot("simplify")
    rows = [
        ("raw paths simplified (vertices p50)", lambda d: f"{d['paths']} ({d['raw_vertices_p50']:.0f})"),
        ("time p50: OMPL / ours", lambda d: f"{d['ompl_ms_p50']:.0f} / {d['shortcut_ms_p50']:.0f} ms"),
        ("speed-up p50 (per path)", lambda d: f"{d['speedup_p50']:.1f}×"),
        ("validity calls p50: OMPL / ours", lambda d: f"{d['ompl_calls_p50']:.0f} / {d['shortcut_calls_p50']:.0f}"),
        ("path length, ours / OMPL's, p50 / p90", lambda d: f"{d['length_ratio_p50']:.2f} / {d['length_ratio_p90']:.2f}"),
        ("duration of the timed path, ours / OMPL's, p50 / p90",
         lambda d: f"{d['duration_ratio_p50']:.2f} / {d['duration_ratio_p90']:.2f}"),
        ("results failing the dense re-check: OMPL / ours", lambda d: f"{d['invalid_ompl']} / {d['invalid_shortcut']}"),
        ("results colliding on the real meshes (coal): OMPL / ours",
         lambda d: f"{d['colliding_exact_ompl']} / {d['colliding_exact_shortcut']}"),
    ]
    out = ["| figure | " + " | ".join(label for label, _ in runs) + " |", "|---|" + "---|" * len(runs)]
    out += [f"| {name} | " + " | ".join(fn(d) for _, d in runs) + " |" for name, fn in rows]
    notes = "; ".join(f"{label}: {d['machine']['cpu']}, commit {d['commit']}{_speed(d['machine'])}" for label, d in runs)
    return "\n".join(out) + f"\n\n({notes})"


def tables() -> dict[str, str]:
    out = {}
    for name, fn in (("kinematics", kinematics), ("grid", grid), ("online", online), ("scaling", scaling),
                     ("scaling_dense", scaling),
                     ("timing", timing), ("cycle", cycle), ("gripper", gripper),
                     ("mutation", mutation), ("density", density)):
        d = _load(name)
        if d is not None:
            out[name] = fn(d)
    if _per_robot("grid"):
        out["grid_robots"] = grid_all({})
    if _per_robot("simplify"):
        out["simplify"] = simplify({})
    if any(_load(f"cell_{r}") for r, _ in ROBOTS):
        out["cell"] = cell({})
    import sphere_tables  # scripts/, beside this file

    reps = [json.loads(p.read_text()) for p in sphere_tables.reports()]
    if reps:
        out["spheres"] = "\n\n".join(f"**{r['name']}**\n\n" + sphere_tables.table(r) for r in reps)
    for md in ("thesis_table5_1.md", "thesis_table5_1_targets30_obstacles10.md"):
        p = B / md
        if p.is_file():
            out[md] = p.read_text().strip()
    return out


def updated(text: str, t: dict[str, str]) -> tuple[str, list[str], list[str]]:
    """``text`` with every ``<!-- table:NAME -->`` … ``<!-- /table -->`` block replaced by table NAME of ``t``; the
    names of the tables whose block changed, and of those it has no block for."""
    import re

    stale, missing = [], []
    for name, body in t.items():
        pat = re.compile(rf"(<!-- table:{re.escape(name)} -->\n).*?(<!-- /table -->)", re.S)
        new, n = pat.subn(lambda m: m.group(1) + body + "\n" + m.group(2), text)
        if n == 0:
            missing.append(name)
        elif new != text:
            stale.append(name)
        text = new
    return text, stale, missing


def main(argv: list[str] | None = None) -> None:
    """``--update README.md`` rewrites the README's tables from the benchmark JSONs; ``--check README.md`` exits 1
    if any is stale or missing; no arguments prints them."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0].replace("\n", " "),
                                 epilog="Without --update or --check: print the tables.")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--update", metavar="README", type=Path,
                      help="rewrite the <!-- table:NAME --> ... <!-- /table --> blocks of this file")
    mode.add_argument("--check", metavar="README", type=Path,
                      help="exit 1 (and say which) if a table of this file is stale or has no block; write nothing")
    args = ap.parse_args(argv)
    readme = args.update or args.check
    if readme is not None and not readme.is_file():
        ap.error(f"no such file: {str(readme)!r}")
    t = tables()
    if readme is not None:
        text = readme.read_text()
        new, stale, missing = updated(text, t)
        if args.check is not None:
            if stale or missing:
                print(f"{readme}: tables stale {stale}, without a block {missing}; run "
                      f"`python scripts/readme_tables.py --update {readme}`")
                sys.exit(1)
            return
        tmp = readme.with_suffix(".tmp")
        tmp.write_text(new)
        tmp.replace(readme)
        return
    for name, body in t.items():
        print(f"<!-- {name} -->\n{body}\n")


if __name__ == "__main__":
    main()
