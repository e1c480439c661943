"""BENCHMARKS.md rendered from a results.json alone, without measuring anything.

``python benchmarks/report.py results.json > BENCHMARKS.md`` (or ``fabrikc bench --report``).
A section appears only if its suite is in the results.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

METHODS = ("fabrikc", "paper", "jacobian", "dls")


def fmt(x: float | None, digits: int = 1) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _header(res: dict[str, Any]) -> list[str]:
    m = res["machine"]
    block = res.get("block", 20)
    scipy = f", scipy {m['scipy']}" if m.get("scipy") else ""
    return [
        "# Benchmarks\n",
        f"Written by `fabrikc bench`{' (--quick)' if res.get('quick') else ''} on {m['date']}: {m['cpu']}, {m['cores']} cores, "
        f"{m['platform']}; Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}{scipy}, fabrikc {m['fabrikc']}. "
        f"All methods were measured side by side in one run, taking turns in blocks of {block} targets (per call); times are "
        "wall-clock per call of the Python API (`fabrikc.solve`) unless marked batch. The machine is shared and noisy: read "
        "medians. Success is verified by an independent numpy forward kinematics written from eqs. (1)–(2): tip within 1e-3 "
        "robot units, direction within 0.01°, every θ and length inside its limits.\n",
    ] + ([f"Sections measured later by `fabrikc bench --only` on the same machine and merged into this results file: {m['merged']}.\n"]
         if m.get("merged") else [])


def _random(res: dict[str, Any]) -> list[str]:
    L = ["## Random reachable targets (forward kinematics of random configurations inside the limits)\n",
         "Batch columns: wall time of `solve_batch` over all the set's targets on both cores (methods taking turns, median of 5 runs), "
         "per target (a mean, tails included); the DLS column is the same batch with `method=\"dls\"` and, in brackets, its ratio to "
         "FABRIKc: the two kernels compared without the Python call around them.\n",
         "| set | targets | FABRIKc success | paper success | DLS success | FABRIKc it mean / p99 | paper it mean / p99 "
         "| batch µs/solve FABRIKc | batch µs/solve DLS (ratio) |",
         "|---|---|---|---|---|---|---|---|---|"]
    for key, e in res["random"].items():
        f, p, d = e["batch"]["fabrikc"], e["batch"]["paper"], e["batch"]["dls"]
        L.append(f"| {key} | {e['targets']} | {f['success']:.4f} | {p['success']:.4f} | {d['success']:.4f} | "
                 f"{f['iterations']['mean']:.1f} / {f['iterations']['p99']:.0f} | {p['iterations']['mean']:.1f} / {p['iterations']['p99']:.0f} | "
                 f"{f['batch_us_per_solve']:.2f} | {d['batch_us_per_solve']:.2f} ({d['batch_us_per_solve'] / f['batch_us_per_solve']:.2f}×) |")
    for key, e in res.get("family", {}).items():
        f, p = e["success"], e["iterations"]
        us = e["per_call_us"]["fabrikc"]
        L.append(f"| {key} | {e['targets']} | {f['fabrikc']:.4f} | {f['paper']:.4f} | – | {p['fabrikc']['mean']:.1f} / {p['fabrikc']['p99']:.0f} | "
                 f"{p['paper']['mean']:.1f} / {p['paper']['p99']:.0f} | – (one robot per target; per call: median {fmt(us['median'])}, p99 {fmt(us['p99'])}) | – |")
    L += ["\n### One call at a time, every method on the same targets\n",
          f"Every method solves every target, one `fabrikc.solve` call each, the methods taking turns in blocks of {res.get('block', 20)} "
          "targets (each runs warm, as in a loop of calls), in three rounds over the set; a target's time is the median of its three "
          "rounds, and the table gives the median, mean and p99 of those over the targets.\n",
          "| set | method | success | median µs | mean µs | p99 µs | median it | ratio of medians to FABRIKc |",
          "|---|---|---|---|---|---|---|---|"]
    for key, e in res["random"].items():
        base = e["per_call"]["fabrikc"]["us"]["median"]
        for method in METHODS:
            t = e["per_call"][method]
            L.append(f"| {key} ({e['per_call_targets']}) | {method} | {t['success']:.4f} | {t['us']['median']:.1f} | {t['us']['mean']:.1f} | "
                     f"{t['us']['p99']:.1f} | {t['iterations']['median']:.0f} | {t['us']['median'] / base:.2f} |")
    return L


def _scipy_and_batch(res: dict[str, Any]) -> list[str]:
    L = []
    s = res.get("scipy")
    if s:
        L.append(f"\n`scipy.optimize.least_squares` on the same model, box limits and pose residual (case 1, {s['targets']} targets): "
                 f"success {s['scipy_success']:.3f}, median {s['scipy_us']['median']:.0f} µs; FABRIKc on the same targets: success "
                 f"{s['fabrikc_success']:.3f}, median {s['fabrikc_us']['median']:.1f} µs — **{s['ratio_median']:.0f}×**.\n")
    elif "scipy" in res:
        L.append("\n`scipy.optimize.least_squares`: not measured (scipy was not installed).\n")
    b = res.get("batch")
    if b:
        L.append(f"Batch (`solve_batch`, {res['machine']['numba_threads']} threads): **{b['solves_per_second']:,.0f} case-1 solves/s** "
                 f"on {b['targets']:,} targets (success {b['success']:.4f}).\n")
    return L


def _budget(res: dict[str, Any]) -> list[str]:
    budgets = list(next(iter(res["budget"].values())))
    L = ["### Iteration budget\n",
         "`max_iter` bounds all the work of a solve (reaching iterations, Gauss–Newton steps, escape iterations): success on random "
         "targets with direction, by budget (the largest `iterations` used in brackets).\n",
         "| set | " + " | ".join(f"max_iter {k}" for k in budgets) + " |", "|---|" + "---|" * len(budgets)]
    for key, rows in res["budget"].items():
        L.append(f"| {key}/pose | " + " | ".join(f"{rows[k]['success']:.4f} ({rows[k]['max_iterations']})" for k in budgets) + " |")
    return L + [""]


def _tracking(res: dict[str, Any]) -> list[str]:
    L = ["### Tracking a path: every solve starts from the previous solution\n",
         "A control loop passes the last solution as `initial`: the poses of a smooth path through random configurations (bending "
         "vectors and lengths interpolated, about 1 % of their ranges apart), each method starting from its own previous solution, "
         "taking turns in blocks of targets, in three rounds over the path (a pose's time is the median of its rounds). With direction.\n",
         "| robot | method | success | median µs | p99 µs | mean it | max it | ratio of medians to FABRIKc |",
         "|---|---|---|---|---|---|---|---|"]
    for key, e in res["tracking"].items():
        base = e["fabrikc"]["us"]["median"]
        for method in METHODS:
            t = e[method]
            L.append(f"| {key} ({e['targets']}) | {method} | {t['success']:.4f} | {t['us']['median']:.1f} | {t['us']['p99']:.1f} | "
                     f"{t['iterations']['mean']:.2f} | {t['iterations']['max']:.0f} | {t['us']['median'] / base:.2f} |")
    return L + [""]


def _cli(res: dict[str, Any]) -> list[str]:
    return [f"CLI: `fabrikc solve` on one target, fresh process, warm compile cache: median **{res['cli']['median_s']:.2f} s** wall.\n"]


def _first_call(res: dict[str, Any]) -> list[str]:
    e = res["first_call"]

    def runs(seconds: list[float]) -> str:
        return ", ".join(f"{x:.1f}" for x in seconds)

    return [f"First call in a fresh install (a copy of the package without its compiled cache, in its own process; the call "
            f"timed inside it, compiling included), taking turns: `fabrikc.solve` of case 1 median **{e['median_solve_s']:.1f} s** "
            f"({runs(e['solve_s'])}; goal ≤ 30 s), `fabrikc.solve_batch` of one row median **{e['median_batch_s']:.1f} s** "
            f"({runs(e['batch_s'])}).\n"]


def _fig5(res: dict[str, Any]) -> list[str]:
    L = ["## Case 1 (Fig. 5): error against iteration\n", "| start | method | converged | iterations | error after iteration 1 (mm) |",
         "|---|---|---|---|---|"]
    for key, e in res["fig5"]["runs"].items():
        start, method = key.split("/")
        L.append(f"| {start} | {method} | {e['converged']} | {e['iterations']} | {fmt(e['error_after_first'], 4)} |")
    return L


def _table4(res: dict[str, Any]) -> list[str]:
    t4 = res["table4"]
    L = [f"\n## Case 2 (Table IV): inspection workload\n\n{t4['targets']} views of the point {t4['center']} at {t4['viewing_distance']} mm, "
         "the tip pointing at it (viewing directions within 40° of +z; steeper views are out of this robot's reach). Averages over the solved views.\n",
         "| method | solved | average iterations | max iterations | average time (s) | max time (s) |", "|---|---|---|---|---|---|",
         "| paper, MATLAB (Table IV) FABRIKc | – | 44.56 | 112 | 0.0222 | 0.0826 |",
         "| paper, MATLAB (Table IV) Jacobian | – | 1604.8 | 1722 | 0.1926 | 0.2177 |"]
    for method in METHODS:
        e = t4["methods"][method]
        L.append(f"| {method} | {e['solved']}/{t4['targets']} | {fmt(e['average_iterations'])} | {e['max_iterations']} | "
                 f"{fmt(e['average_time_s'], 7)} | {fmt(e['max_time_s'], 7)} |")
    return L


def _crvis(res: dict[str, Any]) -> list[str]:
    L = ["\n## External set: CRVisToolkit (`benchmarks/data/crvis`)\n",
         "Their own figures (README there, first 100 cases × 6 starts, 0.1 mm / 1 mrad): their FABRIKc 86 % at 0.9 ms median solver "
         "loop, their Newton–Raphson about 1 % at 54 ms. Ours, 1e-3 mm / 0.01°, one straight start:\n",
         "| set | targets | FABRIKc success | paper success | FABRIKc median µs/call |", "|---|---|---|---|---|"]
    for key, e in res["crvis"].items():
        per = e.get("per_call_fabrikc_us")
        L.append(f"| {key} | {e['targets']} | {e['success']['fabrikc']:.4f} | {e['success']['paper']:.4f} | {fmt(per['median']) if per else '–'} |")
    return L


def _unreachable(res: dict[str, Any]) -> list[str]:
    L = ["### Unreachable targets: a fast, honest \"no\"\n",
         "Per robot, targets beyond its reach (1.05–3 reaches from the base, random directions) and reachable positions with random "
         "directions that neither FABRIKc nor DLS reaches (kept from a larger random draw), one `fabrikc.solve` each (median of three "
         "rounds per target). Beyond reach is answered before the first iteration; an impossible direction at the first stall where "
         "a proof applies (the wrist's, then for two continuum segments the pair's branch and bound, for three the shell's band), "
         "else after the whole budget (\"not converged\"). Goal: a mean of at most 100 µs per target over both halves.\n",
         "| robot | half | targets | mean µs | median µs | p99 µs | reasons |", "|---|---|---|---|---|---|---|"]
    for key, e in res["unreachable"].items():
        for half in ("beyond_reach", "impossible_direction"):
            g = e[half]
            reasons = ", ".join(f"{k}: {v}" for k, v in sorted(g["reasons"].items()))
            L.append(f"| {key} | {half.replace('_', ' ')} | {g['targets']} | {g['us']['mean']:.1f} | {g['us']['median']:.1f} | "
                     f"{g['us']['p99']:.0f} | {reasons} |")
        L.append(f"| {key} | **both** | | **{e['mean_us']:.0f}** | | | |")
    return L + [""]


def _formats(res: dict[str, Any]) -> list[str]:
    f = res["formats"]
    L = ["### The command line's output formats\n",
         f"`fabrikc solve case1.toml --targets FILE --format csv|jsonl --out FILE` on {f['targets']:,} targets with direction (reading "
         "and checking the CSV, solving, writing), in this process, against `solve_batch` on the same targets already in memory, "
         "taking turns (median of 3). Peak memory: the same command in a fresh process. Goals: CSV at least 50 %, JSON Lines at least 25 % "
         "of `solve_batch`.\n",
         "| | rows/s | of solve_batch | peak RSS MB |", "|---|---|---|---|",
         f"| solve_batch | {f['batch_solves_per_second']:,.0f} | 100 % | |"]
    for fmt in ("csv", "jsonl"):
        r = f[fmt]
        L.append(f"| --format {fmt} | {r['rows_per_second']:,.0f} | {100 * r['ratio_to_batch']:.0f} % | {fmt_mb(r['peak_rss_mb'])} |")
    return L + [""]


def fmt_mb(x: float | None) -> str:
    return "–" if x is None else f"{x:.0f}"


def _sampling(res: dict[str, Any]) -> list[str]:
    s = res["sampling"]
    rates = ", ".join(f"{k} {v:,.0f}" for k, v in s["targets_per_second"].items())
    return [f"`fabrikc.random_targets` ({s['targets']:,} targets, median of 5): {rates} targets/s.\n"]


def _actuation(res: dict[str, Any]) -> list[str]:
    a = res["actuation"]
    return [f"`fabrikc.actuation` on {a['configurations']:,} configurations of a three-segment, nine-tendon robot (median of 5): "
            f"**{a['per_second']:,.0f} configurations/s** (goal 10,000,000).\n"]


def _path(res: dict[str, Any]) -> list[str]:
    L = ["### Following a path (`fabrikc.solve_path`)\n",
         "Smooth paths through random configurations (bending vectors and lengths interpolated, about 1 % of their ranges apart), "
         "from the path's first configuration. The tracker: every waypoint from the previous solution in one compiled loop (the "
         "nearest solution, bends pulled towards straight in proportion to the target's motion). `solve_path` (its default) then "
         "looks ahead: where the tracked solution stepped over 2.5× the path's median step, the branch after that place, tracked "
         "backwards, is blended in over the waypoints before it (`fabrikc._replan`); where no blend of the two keeps the steps "
         "under that, another solution of a waypoint before the place, tracked over it, is blended in instead. Step: the change "
         "between consecutive solutions, L∞ in range-normalized bend-vector coordinates, against the path's own largest. Time: the "
         "call's wall time per waypoint, with the look-ahead and by the tracker alone (`lookahead=False`), taking turns (median of "
         "5 runs, the call's Python included), and each waypoint's own time inside the tracker's compiled loop (a monotonic clock "
         "read around each waypoint's solve; the median of 5 runs of the path): its median and p99 over the path. Goals: "
         "every waypoint solved, no jump, largest step at most 2× the path's own, at most 10 µs median per waypoint.\n",
         "| robot | waypoints | success | jumps | largest step | path's own | ratio | tracker alone: ratio | µs per waypoint | tracker alone: µs per waypoint | median µs | p99 µs |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, e in res["path"].items():
        each = f"{e['us_median']:.1f} | {e['us_p99']:.1f}" if "us_median" in e else "– | –"
        alone = f"{e['tracker_step_ratio']:.2f}" if "tracker_step_ratio" in e else "–"
        alone_us = f"{e['tracker_us_per_waypoint']:.1f}" if "tracker_us_per_waypoint" in e else "–"
        L.append(f"| {key} | {e['waypoints']} | {e['success']:.4f} | {e['jumps']} | {e['largest_step']:.4f} | {e['path_largest_step']:.4f} | "
                 f"{e['step_ratio']:.2f} | {alone} | {e['us_per_waypoint']:.1f} | {alone_us} | {each} |")
    return L + [""]


def _path_spread(res: dict[str, Any]) -> list[str]:
    rows = res["path_spread"]
    first = next(iter(rows.values()))
    L = [f"Not one path but {first['paths']} per robot (the same generator and spacing, seeds 1–{first['paths']}, "
         f"{first['waypoints']} waypoints each), untimed, by `solve_path` and by the tracker alone: the paths within the step goal, "
         "the paths that flag a jump, success over all their waypoints, and each path's largest step over its own; then "
         f"{first.get('held_out', 0)} paths of seeds held out from the choice of the look-ahead's constants (seeds 37–"
         f"{36 + first.get('held_out', 0)}; the constants were chosen on seeds 1–36); then {first.get('fresh', 0)} paths of seeds "
         f"85–{84 + first.get('fresh', 0)}, first solved after the look-ahead's third branches (`fabrikc._replan`, step 4) were "
         "designed on failures among seeds 1–84; then paths ten times finer (0.1 % of the "
         "ranges apart, as a 1 kHz loop sees a slow motion, seeds 1–4, 2000 waypoints each; and "
         f"{first.get('slow_held_out', 0)} more of seeds 5–{4 + first.get('slow_held_out', 0)}, first solved after the look-ahead was last "
         "changed).\n",
         "| robot | paths within 2× | tracker alone | paths with a jump | tracker alone | success | ratios (sorted) | held out: within 2× | tracker alone | with a jump | tracker alone | success | fresh: within 2× | with a jump | success | finer: within 2× | finer: ratios | finer, held out: within 2× |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, e in rows.items():
        ratios = ", ".join(f"{r:.2f}" for r in sorted(e["ratios"]))
        slow = e.get("slow_ratios")  # results from before the finer paths were measured have none
        finer = (f"{e['slow_within_goal']} of {len(slow)}", ", ".join(f"{r:.2f}" for r in sorted(slow))) if slow else ("–", "–")
        if "held_out" in e:
            held = (f"{e['held_out_within_goal']} of {e['held_out']} | {e['tracker_held_out_within_goal']} | {e['held_out_with_jumps']} | "
                    f"{e['tracker_held_out_with_jumps']} | {e['held_out_success']:.4f}")
            alone = (str(e["tracker_within_goal"]), str(e["tracker_with_jumps"]))
        else:
            held, alone = "– | – | – | – | –", ("–", "–")
        fresh = (f"{e['fresh_within_goal']} of {e['fresh']} | {e['fresh_with_jumps']} | {e['fresh_success']:.4f}" if "fresh" in e
                 else "– | – | –")
        slow_held = f"{e['slow_held_out_within_goal']} of {e['slow_held_out']}" if "slow_held_out" in e else "–"
        L.append(f"| {key} | {e['within_goal']} of {e['paths']} | {alone[0]} | {e['with_jumps']} | {alone[1]} | {e['success']:.4f} | {ratios} | "
                 f"{held} | {fresh} | {finer[0]} | {finer[1]} | {slow_held} |")
    return L + [""]


def _dask(res: dict[str, Any]) -> list[str]:
    d = res["dask"]
    if d is None:
        return ["Dask: not measured (the dask extra was not installed).\n"]
    L = [f"### Dask: `solve_batch(..., client=)` on {d['targets']:,} case-1 targets\n",
         "Local clusters of worker processes with one thread each on this machine, against the local all-core run, block by block "
         "(1,000,000 targets) taking turns; results compared bit for bit. Goal: two workers at 80 % of the local throughput or more.\n",
         "| run | solves/s | of local | identical |", "|---|---|---|---|", f"| local | {d['local_solves_per_second']:,.0f} | 100 % | |"]
    for r in d["clusters"]:
        L.append(f"| {r['workers']} worker(s) | {r['solves_per_second']:,.0f} | {100 * r['ratio_to_local']:.0f} % | {r['identical']} |")
    return L + [""]


def _workspace(res: dict[str, Any]) -> list[str]:
    w = res["workspace"]
    return [f"Workspace map (`fabrikc.workspace`, case 1): {w['voxels']:,} voxels × {w['directions']} directions ({w['nominal_queries']:,} "
            f"queries nominally; the centres beyond reach are answered by the proof, and directions only where the position is "
            f"reachable) in **{w['seconds']:.1f} s** (goal 60 s); {w['reachable_voxels']:,} reachable voxels. Against 2,000,000 "
            f"forward-kinematics samples: {w['fk_interior_marked_reachable']:,} of the {w['fk_interior_voxels']:,} voxels inside the "
            f"sampled region (every neighbour sampled too) are marked reachable; {w['fk_band_voxels']:,} sampled voxels form the boundary band.\n"]


def _scene_row(e: dict[str, Any]) -> str:
    bank = f"{e['bank_ms']:.0f}" if "bank_ms" in e else "–"
    return (f"| {e['robot']} | {e['scene']} | {e['targets']} | {e['success']:.4f} | {e['in_collision']} | {e['median_us']:.0f} | "
            f"{e['p99_us']:.0f} | {e['mean_restarts']:.2f} | {e['blind_clear']:.2f} | {bank} |")


def _obstacles(res: dict[str, Any]) -> list[str]:
    L = ["### Among obstacles: CR-Solver's sphere scenes (`benchmarks/data/crsolver`)\n",
         "Position + direction targets made by CR-Solver's protocol (tips of random collision-free configurations), one "
         "`fabrikc.solve(robot, p, z, obstacles=scene, tol=1e-5)` each, one core, wall time per call in a loop of such calls (the checks "
         "run after the loop). Success: tip within 1e-5 m, "
         "direction within 1e-6 rad, limits kept and the body (radius 0.1 m) clear of every sphere, checked by a clearance "
         "computed in the benchmark from the independent forward kinematics (2001 points per segment and the 1-Lipschitz bound "
         "between them, intervals it cannot clear sampled 64 times finer, up to four times). Restarts: the solver's own plus the seeded restarts among obstacles. Blind: the same solve without "
         "the scene, clear by chance. Each robot's seed bank among each scene is built before the timed loop, as the first query "
         "there that needs seeds would (once per robot and scene; its time is the last column). Goals: success ≥ 99.5 % on every row; median ≤ 200 µs, p99 ≤ 5 ms.\n",
         "| robot | scene | targets | success | in collision | median µs | p99 µs | mean restarts | blind solve clear | seed bank ms |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for e in res["obstacles"]:
        L.append(_scene_row(e))
    return L + [""]


def _poses(res: dict[str, Any]) -> list[str]:
    L = ["### Full-pose targets (`solve(..., orientation=)`)\n",
         "Random reachable full poses: forward kinematics (the benchmark's own, `_reference.tip_frames`) of random configurations "
         "inside the limits. Batch: `solve_batch(..., orientations=)` on every pose; per call: one `solve(robot, p, orientation=R)` "
         "beside one `solve(robot, p, z)` for the same position and direction, taking turns (medians). Success: tip within 1e-3 mm, "
         "the angle of R_tipᵀ R* within 1e-6 rad, limits kept. Goals: success ≥ 99.9 %, per-call median ≤ 2× the position+direction solve.\n",
         "| robot | poses | batch success | per-call poses | per-call success | pose median µs | p99 µs | position+direction median µs | ratio | pose iterations (median / p99) |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for key, e in res["poses"].items():
        L.append(f"| {key} | {e['targets']:,} | {e['batch_success']:.4f} | {e['per_call_targets']:,} | {e['per_call_success']:.4f} | "
                 f"{e['pose_us']['median']:.1f} | {e['pose_us']['p99']:.0f} | {e['direction_us']['median']:.1f} | {e['ratio_of_medians']:.2f} | "
                 f"{e['pose_iterations']['median']:.0f} / {e['pose_iterations']['p99']:.0f} |")
    return L + [""]


def _solve_all(res: dict[str, Any]) -> list[str]:
    a = res["solve_all"]
    L = ["### Every solution (`fabrikc.solve_all`)\n",
         f"Random full poses of case 1 (three segments of fixed length: six variables, finitely many solutions). Reference: an "
         f"exhaustive search written in the benchmark, independent of the solver: Levenberg–Marquardt on (θ, δ) from "
         f"{a['reference_starts']:,} scrambled Sobol starts per pose on the benchmark's own forward kinematics, solutions verified "
         f"(1e-6 mm, 1e-9 rad) and deduplicated as `solve_all` does (`step_sizes` > 1e-3); a reference solution counts as found when "
         f"a member of `solve_all`'s set lies within 1e-2 of it. Goals: recall ≥ 99 %, median ≤ 1 ms per pose.\n",
         f"- {a['poses']} poses, {a['reference_solutions']} reference solutions (poses by count: "
         + ", ".join(f"{k}: {v}" for k, v in sorted(a['counts'].items())) + f"); **recall {100 * a['recall']:.1f} %** "
         f"({a['found']}/{a['reference_solutions']}); {a['extra_verified']} verified members beyond the reference's.",
         f"- `solve_all` per pose: **median {a['solve_all_ms']['median']:.2f} ms**, p99 {a['solve_all_ms']['p99']:.1f} ms; "
         f"the reference {a['reference_s_per_pose']:.1f} s per pose."]
    c = res.get("family_cover")
    if c is not None:
        L.append(f"- A continuous family (case 1, position + direction: a one-dimensional self-motion), {c['targets']} targets: "
                 f"{c['samples_per_target']} solutions per target from random starts (verified) are within **{c['cover_max']:.3f}** "
                 f"(`step_sizes`, the largest over all targets; median per target {c['cover_median']['median']:.3f}) of one of "
                 f"the {c['members']} members `solve_all` returns; `solve_all` median {c['solve_all_ms']['median']:.2f} ms per target.")
    d = res.get("micsolver_demo")
    if d is not None:
        L.append(f"- micsolver's demo (three segments of length 1, max_bend 180°, its position and quaternion): **{d['count']} "
                 f"solutions** (θ in degrees: {d['thetas_deg']}); the exhaustive search finds {d['reference_solutions']}; "
                 "micsolver reports 4, 2 of them with every θ ≤ 180°.")
    return L + [""]


def _obstacle_poses(res: dict[str, Any]) -> list[str]:
    rows = res["obstacle_poses"]
    total = sum(e["targets"] for e in rows)
    met = sum(round(e["success"] * e["targets"]) for e in rows)
    L = ["### Among obstacles, full poses (CR-Solver's `.pose.csv`: the same targets with the tip's whole rotation)\n",
         f"As above with `solve(robot, p, orientation=q, obstacles=scene, tol=1e-5)`, the first {rows[0]['targets']} targets of every "
         "file; success also needs the angle of R_tipᵀ R* within 1e-6 rad (the benchmark's own forward kinematics). "
         f"All files: **{met}/{total} = {100 * met / total:.2f} %**. Goal (issue 14): ≥ 99.5 % on every row.\n",
         "| robot | scene | targets | success | in collision | median µs | p99 µs | mean restarts | blind solve clear | seed bank ms |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for e in rows:
        L.append(_scene_row(e))
    return L + [""]


#: (the results key a section needs, its renderer), in the order of the page.
SECTIONS: list[tuple[str, Callable[[dict[str, Any]], list[str]]]] = [
    ("random", _random),
    ("batch", _scipy_and_batch),
    ("budget", _budget),
    ("tracking", _tracking),
    ("cli", _cli),
    ("first_call", _first_call),
    ("unreachable", _unreachable),
    ("formats", _formats),
    ("sampling", _sampling),
    ("actuation", _actuation),
    ("path", _path),
    ("path_spread", _path_spread),
    ("dask", _dask),
    ("workspace", _workspace),
    ("obstacles", _obstacles),
    ("obstacle_poses", _obstacle_poses),
    ("poses", _poses),
    ("solve_all", _solve_all),
    ("fig5", _fig5),
    ("table4", _table4),
    ("crvis", _crvis),
]


def render(res: dict[str, Any]) -> str:
    """The markdown of a results dict (as results.json holds it)."""
    lines = _header(res)
    for key, section in SECTIONS:
        if key in res:
            lines += section(res)
    lines.append("\nRaw figures: `benchmarks/results.json`.\n")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: report.py RESULTS.json  (prints the markdown)", file=sys.stderr)
        return 2
    sys.stdout.write(render(json.loads(Path(args[0]).read_text())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
