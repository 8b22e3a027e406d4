"""Moving-obstacle figures of a benchmark's run records (issue #14).

    tracker_figures(records) -> dict   per (scenario, tracker): success, contacts, replans, waits,
                                       tracker error against truth, processing time, detection delay,
                                       simulated control-loop rate

``records`` are ``robonav-result/1`` records of agent runs (``results.jsonl`` of ``robonav bench``).
The tracker's figures come from the ``tracker`` summary TPEM adds to each plan / wait output
(:meth:`robonav.execution.perception_tracker.PerceptionTracker.summary`): per frame the processing
CPU time and, for every confirmed track, its position / velocity error against the nearest true
moving object (evaluation only). The detection delay is the first time a track matched a mover
minus that mover's motion start (movers already moving at t = 0 count from the first frame).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np


def _pct(values, q):
    return None if not values else round(float(np.percentile(values, q)), 4)


def _outputs(record: dict):
    for d in record.get("decisions", []):
        out = d.get("output") or {}
        if d.get("tool") == "observe":
            yield from out.get("tries", [])
        else:
            yield out


def tracker_figures(records: list[dict], motion_start: dict | None = None) -> dict:
    """Figures per ``"<scenario>/<tracker>"`` (see the module docstring). ``motion_start``: optional
    {(scene name, object id): motion start [s]} for the detection delay."""
    groups: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        groups[f"{r.get('scenario')}/{r.get('tracker', 'oracle')}"].append(r)
    out = {}
    for key, recs in sorted(groups.items()):
        pos, vel, proc, delay, loop_hz, waits = [], [], [], [], [], []
        for r in recs:
            first: dict[str, float] = {}
            n_wait = 0
            for o in _outputs(r):
                tr = o.get("tracker") or {}
                proc.extend(tr.get("processing_ms") or [])
                for e in tr.get("errors") or []:
                    if e.get("pos_err_m") is not None:
                        pos.append(e["pos_err_m"])
                        vel.append(e["vel_err_mps"])
                for oid, t in (tr.get("first_seen_s") or {}).items():
                    first.setdefault(oid, t)
                if "waited_s" in o:
                    n_wait += 1
            waits.append(n_wait)
            if motion_start:
                for oid, t in first.items():
                    t0 = motion_start.get((r.get("scene"), oid))
                    if t0 is not None:
                        delay.append(max(0.0, t - t0))
            t = np.asarray((r.get("executed") or {}).get("t") or [], dtype=float)
            if len(t) > 1:
                dt = np.diff(t)
                dt = dt[dt > 0]
                if len(dt):
                    loop_hz.append(float(1.0 / np.max(dt)))
        ok = [bool(r.get("success")) and not r.get("collided") for r in recs]
        out[key] = {
            "trials": len(recs), "success": int(sum(ok)), "success_rate": round(sum(ok) / len(recs), 3),
            "contacts": int(sum(bool(r.get("collided")) for r in recs)),
            "replans_mean": round(float(np.mean([r.get("replans", 0) for r in recs])), 2),
            "waits_mean": round(float(np.mean(waits)), 2),
            "failures": sorted({(r.get("failure") or {}).get("kind", "") for r in recs if not r.get("success")} - {""}),
            "pos_err_m": {"median": _pct(pos, 50), "p95": _pct(pos, 95), "n": len(pos)},
            "vel_err_mps": {"median": _pct(vel, 50), "p95": _pct(vel, 95)},
            "processing_ms": {"median": _pct(proc, 50), "p95": _pct(proc, 95), "frames": len(proc)},
            "detection_delay_s": {"median": _pct(delay, 50), "p95": _pct(delay, 95), "n": len(delay)},
            "min_control_rate_hz": round(min(loop_hz), 1) if loop_hz else None,
        }
    return out
