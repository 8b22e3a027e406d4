"""Benchmark resume (issue 15, item 7): a resume with other options is refused before anything
runs; a torn last line of ``results.jsonl`` is cut off, never glued to the next record; the
spawned workers die with the main process, even when it is killed with SIGKILL."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hostile_inputs import assert_refused, cli

from robonav.bench.runner import RESULTS_FILE, BenchOptions, load_results, plan_trials, repair_results, run_bench

pytestmark = pytest.mark.timeout(900)
HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def one_trial(tmp_path_factory):
    out = tmp_path_factory.mktemp("resume")
    recs = run_bench(plan_trials(["S1"], 1, ["rules"], 0), BenchOptions(seed=0), out, workers=1)
    assert len(recs) == 1 and recs[0]["bench_options"]["seed"] == 0
    return out


def copy_of(one_trial, tmp_path):
    d = tmp_path / "b"
    shutil.copytree(one_trial, d)
    return d


@pytest.mark.parametrize("option, value, words", [
    ("--seed", "1", ["seed 0 (now 1)"]),
    ("--detector", "oracle", ["detector 'geometric' (now 'oracle')"]),
    ("--memory", "{tmp}/mem", ["memory None"]),
])
def test_a_resume_with_other_options_is_refused_before_anything_runs(one_trial, tmp_path, option, value, words):
    """Trials used to be matched on (scenario, configuration, trial) alone: another --seed ran
    nothing and the summary was labelled with the new seed."""
    d = copy_of(one_trial, tmp_path)
    before = (d / RESULTS_FILE).read_bytes()
    code, out, err = cli("bench", "--scenarios", "S1", "--trials", "2", "--workers", "1", "--out", d,
                         option, value.replace("{tmp}", str(tmp_path)))
    assert_refused(code, out, err, "--out", *words)
    assert (d / RESULTS_FILE).read_bytes() == before and not (d / "summary.json").exists()


def test_records_without_their_options_are_refused(one_trial, tmp_path):
    d = copy_of(one_trial, tmp_path)
    rec = load_results(d / RESULTS_FILE)[0]
    rec.pop("bench_options")
    (d / RESULTS_FILE).write_text(json.dumps(rec) + "\n")
    code, out, err = cli("bench", "--scenarios", "S1", "--trials", "1", "--out", d)
    assert_refused(code, out, err, "without their options")


def test_a_torn_last_line_is_cut_and_the_next_record_starts_on_its_own_line(one_trial, tmp_path):
    d = copy_of(one_trial, tmp_path)
    good = (d / RESULTS_FILE).read_text()
    torn = json.dumps(dict(json.loads(good), trial=1))[:700]         # an interrupted write of trial 1
    (d / RESULTS_FILE).write_text(good + torn)
    recs = run_bench(plan_trials(["S1"], 2, ["rules"], 0), BenchOptions(seed=0), d, workers=1)
    lines = (d / RESULTS_FILE).read_text().splitlines()
    assert len(lines) == 2 and [json.loads(ln)["trial"] for ln in lines] == [0, 1]   # every line a whole record
    assert [r["trial"] for r in recs] == [0, 1] and not recs[1]["collided"]


def test_repair_keeps_a_complete_record_that_lacks_only_its_newline(tmp_path):
    f = tmp_path / RESULTS_FILE
    f.write_text('{"trial": 0}\n{"trial": 1}')
    assert repair_results(f) == 0 and f.read_text() == '{"trial": 0}\n{"trial": 1}\n'
    f.write_text('{"trial": 0}\n{"tri')
    assert repair_results(f) == 5 and f.read_text() == '{"trial": 0}\n'


POOL = r"""
import sys, time
from pathlib import Path
from pool_helpers import mark_and_sleep
from robonav.bench.executors import worker_pool
d = Path(sys.argv[1])
pool = worker_pool(2)
futs = [pool.submit(mark_and_sleep, str(d / f"w{i}"), 300) for i in range(2)]
while len(list(d.glob("w*"))) < 2:      # both workers past their initializer and busy
    time.sleep(0.1)
print(" ".join(sorted(f.read_text() for f in d.glob("w*"))), flush=True)
time.sleep(600)
"""


def test_workers_die_when_the_main_process_is_killed(tmp_path):
    """SIGKILL of ``robonav bench`` used to leave its spawned workers running (~1.8 GB each)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.Popen([sys.executable, "-c", POOL, str(tmp_path)], stdout=subprocess.PIPE, text=True, env=env)
    try:
        line = p.stdout.readline().strip()     # the test's timeout bounds the wait
        workers = [int(w) for w in line.split()]
        assert len(set(workers)) == 2 and all(_alive(w) for w in workers), line
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
        deadline = time.monotonic() + 20
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers), "workers outlived the main process"
    finally:
        if p.poll() is None:
            p.kill()


def _alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False
