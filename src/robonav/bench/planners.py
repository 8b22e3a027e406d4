"""``robonav bench planners``: registered planners (and optionally a peer) on the same joint-space
queries, one row per (query, planner).

Suites (:mod:`robonav.bench.planner_suites`): ``easy`` (default: S1-S4, the scene's start to each
goal), ``blocked`` (S3 / S4 goal-to-goal queries whose straight segment is blocked) and ``hard``
(the MotionBenchMaker-style families of :mod:`robonav.bench.hard`). Obstacles are the scenes'
**true** objects (the planner is measured, not perception), inflated by the default margins
(``SafetyMargins()``: sigma_i = d_safe = 2 cm); the goal configurations are computed once per query
and shared by every planner. Each planner runs through :func:`robonav.planning.planners.plan`
(start/goal checks, planner, simplification, final validation by conservative advancement); by
default with ``try_direct=False``, so the planner itself is measured even where the straight
segment would do (``--direct`` tries it first, as TPEM does and as the peer always does). The
accepted path is then time-parameterised at velocity scale 1.0 with certified blends
(:func:`time_parameterize`, what TPEM executes).

Peer (``--peer roboplan``, :mod:`robonav.bench.peers`): the same queries, the same geometry with the
padding built in, run in the same process right before or after ours (alternating per query); its
paths are checked by the same dense checker.

Row fields (``planners.jsonl``): ``suite``, ``scenario`` (the scenario or hard family),
``scene_seed``, ``goal_index`` (the query's index in its scene), ``problem`` (a label),
``direct_free`` (the straight segment from the start to some goal configuration is certified
free), ``planner``, ``status`` (``PlanResult.status``, the peer's status, or ``hung`` / ``error``
for a trial that did not return), ``ok``, ``planning_time_s`` (the whole ``plan`` call: planning +
simplification + validation; wall clock), ``cpu_time_s`` (CPU time of the call), ``timings`` per
stage, ``n_checked_states``, ``check_time_s``, ``checked_states_per_s`` (collision passes per
second of collision-pass time), ``path_length_rad``, ``waypoints``, ``duration_s``,
``time_optimal_s`` (TOPP-RA optimum on the same geometry), ``lower_bound_s`` (per-joint
rest-to-rest bound), ``optimality_ratio`` (duration / time-optimal), ``bound_ratio`` (duration /
lower bound), ``dense_min_clearance_m`` (independent check: the accepted path resampled so no
robot point moves more than ``DENSE_STEP_M`` between samples, exact ``mj_geomDistance`` from the
robot to every obstacle minus its sigma_i and to the floor minus the floor clearance; the smallest
value), ``endpoints_ok`` (the path starts at the start and ends at one of the goal configurations)
and ``invalid_accepted`` (an accepted path with ``dense_min_clearance_m < 0`` or wrong endpoints).
Peer rows have no timing fields (their paths are not time-parameterised) and add ``rrt_time_s``
and ``shortcut_time_s``.

Summary per (scenario, planner) (``planners_summary.json``, ``planners.md``): ``trials``,
``solved``, ``success_rate``; medians / p95 over the solved trials of the planning time (wall and
CPU), path length, optimality and bound ratios; ``checked_states_per_s`` = all collision passes /
all collision-pass time of the group; ``min_dense_clearance_m``; ``invalid_accepted`` and
``bad_endpoints`` (counts); the same over the group's ``direct_free = false`` queries
(``blocked``). With a peer, ``comparison`` holds per group and planner: success of both, medians
over each one's solved queries, and the time ratio ours / peer of the medians over the queries
*both* solved (wall and CPU), measured in this one run.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from robonav.bench.peers import peer_note
from robonav.bench.planner_suites import Query
from robonav.errors import InputError
from robonav.jsonio import to_jsonable
from robonav.planning.margins import SafetyMargins
from robonav.planning.planners import PLANNERS, path_length, plan
from robonav.planning.scene import FLOOR_ID, build_planning_scene
from robonav.planning.timing import TimeParameterizationError, time_parameterize
from robonav.planning.validation import check_segment
from robonav.robot.model import load_robot
from robonav.world.scenarios import N_GOALS

ROWS_FILE = "planners.jsonl"
SUMMARY_FILE = "planners_summary.json"
MARKDOWN_FILE = "planners.md"
SUMMARY_FORMAT = "robonav-planner-bench/1"
#: Largest travel [m] of any robot point between two samples of the dense clearance check.
DENSE_STEP_M = 0.005
#: Scenarios the planner benchmark runs by default (S5 adds moving obstacles: not a planning problem).
DEFAULT_SCENARIOS = ("S1", "S2", "S3", "S4")
TIME_BUDGET_RANGE_S = (0.01, 60.0)


def parse_planners(text: str | None) -> list[str]:
    if text is None or text.strip().lower() in ("", "all"):
        return list(PLANNERS)
    names = [s.strip() for s in text.split(",") if s.strip()]
    lookup = {p.lower(): p for p in PLANNERS}
    bad = [n for n in names if n.lower() not in lookup]
    if not names or bad:
        raise InputError(f"--planners {text!r}: unknown planner {bad[0] if bad else ''!r} "
                         f"(valid: all, {', '.join(PLANNERS)})")
    return list(dict.fromkeys(lookup[n.lower()] for n in names))


def check_options(goals: int, time_budget_s: float, seed: int) -> None:
    if not 1 <= goals <= N_GOALS:
        raise InputError(f"--goals must be in 1..{N_GOALS}, got {goals}")
    lo, hi = TIME_BUDGET_RANGE_S
    if not (math.isfinite(time_budget_s) and lo <= time_budget_s <= hi):
        raise InputError(f"--time-budget must be in [{lo}, {hi}] s, got {time_budget_s}")
    if seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed}")


def dense_min_clearance(scene, path: Sequence[np.ndarray], step_m: float = DENSE_STEP_M) -> float:
    """Smallest (exact distance - requirement) [m] along ``path``, resampled densely (see module doc)."""
    sig = scene.sigmas
    floor_m = scene.margins.limits.floor_clearance_m
    best = math.inf
    P = [np.asarray(q, dtype=float) for q in path]

    def at(q):
        d = scene.distances(q, distmax=0.1)
        return min([d[k] - sig[k] for k in sig] + [d[FLOOR_ID] - floor_m])

    if len(P) == 1:
        return at(P[0])
    for a, b in zip(P[:-1], P[1:]):
        travel = float(scene.levers.rates(np.abs(b - a)).max())
        n = max(1, int(math.ceil(travel / step_m)))
        for k in range(n):
            best = min(best, at(a + (k / n) * (b - a)))
    return min(best, at(P[-1]))


def run_trial(planner: str, start, goal_configs, scene, robot, time_budget_s: float, seed: int,
              try_direct: bool = False) -> dict:
    """One planner on one problem: the row fields that depend on the planner."""
    c0 = time.process_time()
    res = plan(start, goal_configs, scene, time_budget=time_budget_s, seed=seed, planner=planner, try_direct=try_direct)
    cpu = time.process_time() - c0
    row = {"planner": planner, "status": res.status, "ok": res.ok, "message": res.message,
           "planning_time_s": res.planning_time_s, "cpu_time_s": cpu, "timings": dict(res.timings),
           "n_checked_states": res.n_checked_states, "check_time_s": res.check_time_s,
           "checked_states_per_s": res.checked_states_per_s if res.check_time_s > 0 else None,
           "path_length_rad": res.path_length_rad if res.ok else None, "waypoints": len(res.path),
           "believed_min_clearance_m": res.min_clearance_m if res.ok else None,
           "duration_s": None, "time_optimal_s": None, "lower_bound_s": None, "optimality_ratio": None,
           "bound_ratio": None, "dense_min_clearance_m": None, "endpoints_ok": None, "invalid_accepted": False}
    if not res.ok:
        return row
    try:
        traj = time_parameterize(res.path, robot, 1.0, scene=scene)
        row.update(duration_s=traj.duration_s, time_optimal_s=traj.time_optimal_s, lower_bound_s=traj.lower_bound_s,
                   optimality_ratio=traj.optimality_ratio, bound_ratio=traj.bound_ratio)
    except TimeParameterizationError as e:
        row["message"] = f"time parameterisation failed: {e}"
    _check_path(row, scene, res.path, start, goal_configs)
    return row


def _check_path(row: dict, scene, path, start, goal_configs) -> None:
    """The independent checks of an accepted path (dense clearance, endpoints) into ``row``."""
    dmin = dense_min_clearance(scene, path)
    ends = endpoints_ok(path, start, goal_configs)
    row.update(dense_min_clearance_m=dmin, endpoints_ok=ends, invalid_accepted=bool(dmin < 0.0 or not ends))


def run_peer_trial(peer, start, goal_configs, scene, time_budget_s: float, seed: int) -> dict:
    """The peer on one problem (its paths get the same independent checks as ours)."""
    res = peer.plan(start, goal_configs, time_budget_s, seed)
    row = {"planner": peer.name, "status": res.status, "ok": res.ok, "message": res.message,
           "planning_time_s": res.planning_time_s, "cpu_time_s": res.cpu_time_s,
           "rrt_time_s": res.rrt_time_s, "shortcut_time_s": res.shortcut_time_s,
           "path_length_rad": path_length(res.path) if res.ok else None, "waypoints": len(res.path),
           "dense_min_clearance_m": None, "endpoints_ok": None, "invalid_accepted": False}
    if res.ok:
        _check_path(row, scene, res.path, start, goal_configs)
    return row


def endpoints_ok(path: Sequence[np.ndarray], start, goal_configs, tol: float = 1e-6) -> bool:
    """The path starts at ``start`` and ends at one of ``goal_configs`` (max joint error <= tol [rad])."""
    if len(path) == 0:
        return False
    q0, q1 = np.asarray(path[0], dtype=float), np.asarray(path[-1], dtype=float)
    return bool(np.max(np.abs(q0 - np.asarray(start, dtype=float))) <= tol
                and any(np.max(np.abs(q1 - np.asarray(g, dtype=float))) <= tol for g in goal_configs))


#: A trial still running this long after its budget is killed and recorded as ``hung`` [s]: OMPL's
#: AORRTC can loop inside ``solve`` without polling its termination condition (seen on S3).
HANG_GRACE_S = 60.0


def _isolated_trial(planner, start, goal_configs, scene, robot, time_budget_s, seed, try_direct=False) -> dict:
    """:func:`run_trial` in a forked child with a hard deadline (a planner that ignores its
    termination condition cannot stall the benchmark); the timings are measured in the child."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def child():
        try:
            send.send(run_trial(planner, start, goal_configs, scene, robot, time_budget_s, seed, try_direct))
        except BaseException as e:  # noqa: BLE001 (reported in the row)
            send.send({"planner": planner, "status": "error", "ok": False, "message": f"{type(e).__name__}: {e}"})
        finally:
            send.close()
            os._exit(0)   # skip the interpreter's teardown in the child (about a second here)

    t0 = time.perf_counter()
    proc = ctx.Process(target=child, daemon=True)
    proc.start()
    send.close()
    limit = time_budget_s + HANG_GRACE_S
    row = recv.recv() if recv.poll(limit) else None
    proc.join(5.0)
    if proc.is_alive():
        proc.kill()
        proc.join()
    recv.close()
    if row is None:
        row = {"planner": planner, "status": "hung", "ok": False,
               "message": f"{planner} did not return within {limit:.0f} s (killed)",
               "planning_time_s": time.perf_counter() - t0, "timings": {"direct": 0.0, "solve": 0.0, "simplify": 0.0,
                                                                        "validate": 0.0},
               "n_checked_states": 0, "check_time_s": 0.0}
    base = {k: None for k in ("checked_states_per_s", "path_length_rad", "believed_min_clearance_m", "duration_s",
                              "time_optimal_s", "lower_bound_s", "optimality_ratio", "bound_ratio",
                              "dense_min_clearance_m", "endpoints_ok")}
    base.update({"planning_time_s": time.perf_counter() - t0, "cpu_time_s": None, "timings": {}, "n_checked_states": 0,
                 "check_time_s": 0.0, "waypoints": 0, "invalid_accepted": False, "message": ""})
    return {**base, **row}


def benchmark_planners(queries: Sequence[Query], planners: Sequence[str], time_budget_s: float, out: Path,
                       on_row: Callable[[dict], None] = lambda r: None, isolate: bool = False,
                       try_direct: bool = False, peer=None, meta: dict | None = None) -> dict:
    """Run the benchmark; write ``planners.jsonl``, ``planners_summary.json``, ``planners.md``; return the summary.

    ``queries``: from :mod:`robonav.bench.planner_suites`. ``isolate``: run each of our trials in a
    forked child killed ``HANG_GRACE_S`` after its budget (status ``hung``; off by default: a fork
    of a process with threads can inherit a held lock). ``peer``: a peer planner
    (:func:`robonav.bench.peers.make_peer`), run on every query right before or after ours
    (alternating), never forked. Trial seeds: ``1000 * scene_seed + index``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    robot = load_robot()
    rows: list[dict] = []
    scenes: dict = {}
    with (out / ROWS_FILE).open("w") as f:
        for k, qy in enumerate(queries):
            if qy.scene_key not in scenes:
                scenes.clear()       # queries come grouped by scene: keep one planning scene at a time
                scenes[qy.scene_key] = build_planning_scene(list(qy.primitives), robot, SafetyMargins())
                if peer is not None:
                    peer.set_obstacles(qy.primitives, scenes[qy.scene_key].sigmas)
            pscene = scenes[qy.scene_key]
            valid = sum(1 for q in qy.goals if pscene.is_valid(q))
            free = bool(valid) and pscene.is_valid(qy.start) and any(check_segment(pscene, qy.start, g) for g in qy.goals)
            base = {"suite": qy.suite, "scenario": qy.group, "scene_seed": qy.scene_seed, "goal_index": qy.index,
                    "problem": qy.label, "goal": list(qy.goal_position) if qy.goal_position is not None else None,
                    "ik_solutions": len(qy.goals), "valid_goal_configs": valid, "direct_free": free, "try_direct": try_direct}
            seed = qy.scene_seed * 1000 + qy.index
            runs = [("ours", name) for name in planners] + ([("peer", None)] if peer is not None else [])
            if k % 2 == 1:
                runs = runs[::-1]
            for who, name in runs:
                row = dict(base)
                if who == "peer":
                    row.update(run_peer_trial(peer, qy.start, list(qy.goals), pscene, time_budget_s, seed))
                elif isolate:
                    row.update(_isolated_trial(name, qy.start, list(qy.goals), pscene, robot, time_budget_s, seed,
                                               try_direct))
                else:
                    row.update(run_trial(name, qy.start, list(qy.goals), pscene, robot, time_budget_s, seed, try_direct))
                rows.append(row)
                f.write(json.dumps(_jsonable(row)) + "\n")
                f.flush()
                on_row(row)
    meta = {**(meta or {}), "planners": list(planners), "peer": None if peer is None else peer.describe(),
            "time_budget_s": time_budget_s, "obstacles": "true scene objects",
            "margins": "SafetyMargins() (sigma_i = 0.02 m)", "try_direct": try_direct, "velocity_scale": 1.0,
            "dense_step_m": DENSE_STEP_M,
            "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"}
    summary = summarize_rows(rows, meta)
    (out / SUMMARY_FILE).write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    (out / MARKDOWN_FILE).write_text(markdown_table(summary))
    return summary


def _jsonable(obj):

    return to_jsonable(obj)


def _stat(values, q: float) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    if not v:
        return None
    return float(np.percentile(v, q))


def _group_stats(rs: list[dict]) -> dict:
    ok = [r for r in rs if r["ok"]]
    n_states = sum(int(r.get("n_checked_states") or 0) for r in rs)
    t_check = sum(float(r.get("check_time_s") or 0.0) for r in rs)
    col = lambda k, src=ok: [r.get(k) for r in src]  # noqa: E731
    clear = [r["dense_min_clearance_m"] for r in ok if r.get("dense_min_clearance_m") is not None]
    return {
        "trials": len(rs),
        "solved": len(ok),
        "success_rate": len(ok) / len(rs) if rs else None,
        "statuses": {s: sum(1 for r in rs if r["status"] == s) for s in sorted({r["status"] for r in rs})},
        "planning_time_s": {"median": _stat(col("planning_time_s"), 50), "p95": _stat(col("planning_time_s"), 95)},
        "cpu_time_s": {"median": _stat(col("cpu_time_s"), 50), "p95": _stat(col("cpu_time_s"), 95)},
        "checked_states": n_states,
        "checked_states_per_s": n_states / t_check if t_check > 0 else None,
        "path_length_rad": {"median": _stat(col("path_length_rad"), 50), "p95": _stat(col("path_length_rad"), 95)},
        "optimality_ratio": {"median": _stat(col("optimality_ratio"), 50), "max": _stat(col("optimality_ratio"), 100)},
        "bound_ratio": {"median": _stat(col("bound_ratio"), 50), "max": _stat(col("bound_ratio"), 100)},
        "min_dense_clearance_m": min(clear) if clear else None,
        "invalid_accepted": sum(1 for r in ok if r.get("invalid_accepted")),
        "bad_endpoints": sum(1 for r in ok if r.get("endpoints_ok") is False),
    }


def _query_key(r: dict) -> tuple:
    return r.get("suite"), r["scenario"], r["scene_seed"], r["goal_index"], r.get("problem")


def compare_to_peer(rows: list[dict], peer: str) -> dict:
    """Per group and planner: both success counts, each one's medians over its solved queries and
    the time ratios ours / peer of the medians over the queries both solved (wall and CPU)."""
    by_q = {}
    for r in rows:
        by_q.setdefault(_query_key(r), {})[r["planner"]] = r
    out: dict[str, dict] = {}
    for group in sorted({r["scenario"] for r in rows}):
        qs = [v for k, v in by_q.items() if k[1] == group and peer in v]
        for planner in sorted({p for v in qs for p in v if p != peer}):
            pairs = [(v[planner], v[peer]) for v in qs if planner in v]
            both = [(a, b) for a, b in pairs if a["ok"] and b["ok"]]

            def med(vals):
                return _stat(vals, 50)

            def ratio(key):
                a, b = med([x[key] for x, _ in both]), med([y[key] for _, y in both])
                return a / b if a is not None and b else None

            entry = {"queries": len(pairs), "solved": sum(1 for a, _ in pairs if a["ok"]),
                     "peer_solved": sum(1 for _, b in pairs if b["ok"]), "both_solved": len(both),
                     "median_s": med([a["planning_time_s"] for a, _ in pairs if a["ok"]]),
                     "peer_median_s": med([b["planning_time_s"] for _, b in pairs if b["ok"]]),
                     "median_cpu_s": med([a["cpu_time_s"] for a, _ in pairs if a["ok"]]),
                     "peer_median_cpu_s": med([b["cpu_time_s"] for _, b in pairs if b["ok"]]),
                     "p95_s": _stat([a["planning_time_s"] for a, _ in pairs if a["ok"]], 95),
                     "peer_p95_s": _stat([b["planning_time_s"] for _, b in pairs if b["ok"]], 95),
                     "path_length_rad": med([a["path_length_rad"] for a, _ in both]),
                     "peer_path_length_rad": med([b["path_length_rad"] for _, b in both]),
                     "time_ratio": ratio("planning_time_s"), "cpu_ratio": ratio("cpu_time_s"),
                     "invalid_accepted": sum(1 for a, _ in pairs if a["ok"] and a.get("invalid_accepted")),
                     "peer_invalid_accepted": sum(1 for _, b in pairs if b["ok"] and b.get("invalid_accepted")),
                     "peer_statuses": {s: sum(1 for _, b in pairs if b["status"] == s)
                                       for s in sorted({b["status"] for _, b in pairs})}}
            out.setdefault(group, {})[planner] = entry
    return out


def summarize_rows(rows: list[dict], meta: dict | None = None) -> dict:
    """Per (scenario, planner) aggregates of benchmark rows (see module doc); recomputable from the jsonl."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["planner"]), []).append(r)
    out: dict[str, dict] = {}
    for (scen, planner), rs in groups.items():
        st = _group_stats(rs)
        blocked = [r for r in rs if r.get("direct_free") is False]
        st["blocked"] = _group_stats(blocked) if blocked else None
        out.setdefault(scen, {})[planner] = st
    summary = {"format": SUMMARY_FORMAT, "meta": meta or {}, "groups": out}
    peer = (meta or {}).get("peer")
    if peer:
        summary["comparison"] = compare_to_peer(rows, peer["name"])
    return summary


TABLE_COLUMNS = ("scenario", "planner", "solved", "plan time median (ms)", "plan time p95 (ms)", "CPU median (ms)",
                 "checked states/s", "path length median (rad)", "duration / time-optimal median",
                 "duration / time-optimal max", "duration / bound median", "min dense clearance (mm)", "invalid accepted")
COMPARISON_COLUMNS = ("scenario", "planner", "solved", "peer solved", "median (ms)", "peer median (ms)",
                      "time ratio (both solved)", "CPU ratio (both solved)", "p95 (ms)", "peer p95 (ms)",
                      "path length (rad)", "peer path length (rad)", "invalid accepted (ours / peer)")


def _f(v, scale=1.0, d=1):
    return "n/a" if v is None else f"{v * scale:.{d}f}"


def table_rows(summary: dict) -> list[list[str]]:
    f = _f
    rows = []
    for scen in sorted(summary["groups"]):
        for planner, s in summary["groups"][scen].items():
            rows.append([scen, planner, f"{s['solved']}/{s['trials']}",
                         f(s["planning_time_s"]["median"], 1000), f(s["planning_time_s"]["p95"], 1000),
                         f((s.get("cpu_time_s") or {}).get("median"), 1000),
                         "n/a" if s["checked_states_per_s"] is None else f"{s['checked_states_per_s']:,.0f}",
                         f(s["path_length_rad"]["median"], 1, 2), f(s["optimality_ratio"]["median"], 1, 3),
                         f(s["optimality_ratio"]["max"], 1, 3), f(s["bound_ratio"]["median"], 1, 2),
                         f(s["min_dense_clearance_m"], 1000), str(s["invalid_accepted"])])
    return rows


def comparison_rows(summary: dict) -> list[list[str]]:
    f = _f
    rows = []
    for scen, per in sorted((summary.get("comparison") or {}).items()):
        for planner, c in per.items():
            rows.append([scen, planner, f"{c['solved']}/{c['queries']}", f"{c['peer_solved']}/{c['queries']}",
                         f(c["median_s"], 1000), f(c["peer_median_s"], 1000), f(c["time_ratio"], 1, 2),
                         f(c["cpu_ratio"], 1, 2), f(c["p95_s"], 1000), f(c["peer_p95_s"], 1000),
                         f(c["path_length_rad"], 1, 2), f(c["peer_path_length_rad"], 1, 2),
                         f"{c['invalid_accepted']} / {c['peer_invalid_accepted']}"])
    return rows


def _md(columns, rows) -> list[str]:
    return ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)] + ["| " + " | ".join(r) + " |" for r in rows]


def markdown_table(summary: dict) -> str:
    m = summary.get("meta", {})
    peer = m.get("peer")
    head = (f"Planner benchmark: suite {m.get('suite', 'easy')}, groups {', '.join(m.get('scenarios', []))}, "
            f"seeds {m.get('seeds')}, time budget {m.get('time_budget_s')} s, try_direct {m.get('try_direct')}; "
            f"{m.get('machine', '')}.\n\n")
    text = head + "\n".join(_md(TABLE_COLUMNS, table_rows(summary))) + "\n"
    if peer:
        text += (f"\nAgainst {peer['name']} ({peer.get('settings', '')}), same queries, interleaved; ratio = ours / peer, "
                 "medians over the queries both solved:\n\n" + "\n".join(_md(COMPARISON_COLUMNS, comparison_rows(summary))) + "\n")
    else:
        text += f"\n{peer_note()}.\n"
    return text


def print_table(console, summary: dict) -> None:
    from rich.table import Table

    table = Table(title="planners: success, planning time (incl. simplification + validation), throughput, quality")
    for c in TABLE_COLUMNS:
        table.add_column(c)
    for r in table_rows(summary):
        table.add_row(*r)
    console.print(table)
    if summary.get("comparison"):
        t2 = Table(title=f"against {summary['meta']['peer']['name']} (ratio = ours / peer over queries both solved)")
        for c in COMPARISON_COLUMNS:
            t2.add_column(c)
        for r in comparison_rows(summary):
            t2.add_row(*r)
        console.print(t2)
    elif not summary.get("meta", {}).get("peer"):
        console.print(peer_note(), highlight=False)
