"""The files of one run: ``result.json``, ``motion.png`` and the last ``scene_report.json``."""

from __future__ import annotations

from pathlib import Path

from robonav.jsonio import write_json
from robonav.record import write_record
from robonav.record.figure import plot_motion

#: The files a run writes into its output directory.
RUN_FILES = ("result.json", "motion.png", "scene_report.json")


def write_run_outputs(out_dir: Path, scene, record: dict, report: dict | None) -> dict[str, Path]:
    """DIR/result.json, DIR/motion.png (the executed motion), DIR/scene_report.json (``report``,
    the last perception report, when there is one). Returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"result": out_dir / "result.json", "motion": out_dir / "motion.png"}
    write_record(paths["result"], record)
    if report is not None:
        paths["scene_report"] = out_dir / "scene_report.json"
        write_json(paths["scene_report"], report)
    plot_motion(paths["motion"], scene, record, report)
    return paths
