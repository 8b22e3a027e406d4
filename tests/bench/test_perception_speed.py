"""``robonav bench perception-speed``: per-stage CPU figures that add up, and bad options refused."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from robonav.bench.perception_speed import MAP_PARTS, STAGES
from robonav.cli import app
from robonav.errors import InputError


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("speed")
    r = CliRunner().invoke(app, ["bench", "perception-speed", "--scenarios", "S4", "--scenes", "1", "--views", "2",
                                 "--out", str(out)])
    assert r.exit_code == 0, (r.output, r.exception)
    return json.loads((out / "perception_speed.json").read_text()), (out / "perception_speed.md").read_text()


def test_rows_per_view_and_stages_add_up(run):
    res, md = run
    rows = res["rows"]
    assert [(r["scenario"], r["view"]) for r in rows] == [("S4", 0), ("S4", 1)]
    for r in rows:
        stages = [r[f"cpu_{k}"] for k in STAGES]
        assert all(v >= 0 for v in stages) and all(r[f"cpu_map_{k}"] >= 0 for k in MAP_PARTS)
        # the stages are disjoint parts of the perception CPU time (which also holds the small
        # steps between them), and the map's parts are inside the fusion stage
        assert sum(stages) <= r["cpu_perception"] + 1.0
        assert sum(r[f"cpu_map_{k}"] for k in MAP_PARTS) <= r["cpu_fusion"] + 1.0
        assert r["cpu_total"] == pytest.approx(r["cpu_perception"] + r["cpu_belief"])
        assert r["rays"] > 0 and r["objects"] >= 1
    assert rows[0]["rays"] > rows[1]["rays"]          # the first view casts the denser ray set
    assert set(res["summary"]) == {"first", "later", "all"} and res["summary"]["all"]["frames"] == 2
    assert "cpu_map_rays" in md and "cpu_total_no_render" in md


@pytest.mark.parametrize("args, needle", [
    (["--scenes", "0"], "--scenes"),
    (["--views", "0"], "--views"),
    (["--seed", "-1"], "--seed"),
    (["--scenarios", "S9"], "--scenarios"),
])
def test_bad_options_are_input_errors(tmp_path, args, needle):
    r = CliRunner().invoke(app, ["bench", "perception-speed", *args, "--out", str(tmp_path / "p")])
    assert r.exit_code == 2 or isinstance(r.exception, InputError), (r.exit_code, r.exception)
    assert needle in (r.output + str(r.exception))
    assert not (tmp_path / "p" / "perception_speed.json").exists()


def test_bad_option_exit_2_through_the_cli(tmp_path):
    p = subprocess.run([sys.executable, "-m", "robonav.cli", "bench", "perception-speed", "--views", "0",
                        "--out", str(tmp_path / "p")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--views" in p.stderr and "Traceback" not in p.stderr
