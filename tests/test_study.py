"""The model study (shadelab.analysis.study): samples, distribution, resume, recorded failures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from shadelab.analysis.study import ModelSpec, StudySpec, load_results, run_study, rusinkiewicz_grid
from shadelab.analysis.study.results import Journal, consolidate
from shadelab.analysis.study.summary import pareto_front

MATERIALS = ["blue-acrylic", "chrome", "white-fabric"]
TINY = dict(starts=2, max_nfev=8, samples=(5, 4, 3, 80.0), image=12, cost=False)


def _spec(models=("phong", "blinn", "ward"), materials=MATERIALS):
    return StudySpec(models=[ModelSpec(m) for m in models], materials=list(materials), losses=["ngan2005"], **TINY)


def _numbers(rows):
    """Every column but where and how long (those differ between runs by design); floats as their exact
    hexadecimal form, so that equal means bit for bit and NaN (no op count in a fit row) equals NaN."""
    return [{k: (v.hex() if isinstance(v, float) else v) for k, v in r.items() if k not in ("time_s", "worker")}
            for r in rows]


def test_weights_integrate_the_solid_angle_measure():
    # Mean of cosθi·cosθo over pairs with θi, θo ≤ θm, by the quadrature against the closed form
    # ∫∫ cosθi cosθo dωi dωo / ∫∫ dωi dωo = (π sin²θm)² / (2π (1 − cosθm))² (hand-derived): a wrong
    # Jacobian (no cosθd, no sqrt-mapping factor u) misses it by tens of percent.
    g = rusinkiewicz_grid(96, 96, 48, theta_max=80.0)
    tm = np.radians(80.0)
    exact = (np.pi * np.sin(tm) ** 2) ** 2 / (2 * np.pi * (1 - np.cos(tm))) ** 2
    got = float(np.sum(g.weight * g.cos_i * np.cos(g.theta_o)))
    assert got == pytest.approx(exact, rel=0.02)
    assert np.all(g.L[:, 2] >= np.cos(tm) - 1e-12) and np.all(g.V[:, 2] >= np.cos(tm) - 1e-12)


def test_pareto_front_hand_example():
    pts = [("a", 10, 0.5), ("b", 20, 0.3), ("c", 30, 0.4), ("d", 40, 0.1), ("e", 10, 0.6)]
    assert pareto_front(pts) == ["a", "b", "d"]


def test_results_read_again_are_fresh_copies_and_follow_the_file(tmp_path):
    # load_results keeps the file it read last: a caller's changes must not reach the next caller, and a
    # file written anew (another size or time) must be read anew
    def write(values):
        (tmp_path / "journal.jsonl").unlink(missing_ok=True)
        journal = Journal(tmp_path)
        for i, v in enumerate(values):
            journal.append({"id": f"t{i}", "value": v})
        return consolidate(tmp_path, [f"t{i}" for i in range(len(values))], {"note": "first"})

    path = write([1.5, 2.5])
    rows, meta = load_results(path)
    assert [r["value"] for r in rows] == [1.5, 2.5] and meta == {"note": "first"}
    rows[0]["value"], meta["note"] = -1.0, "changed"
    rows.append({"id": "extra"})
    again, meta2 = load_results(tmp_path)  # the folder: the same file
    assert [r["value"] for r in again] == [1.5, 2.5] and meta2 == {"note": "first"}
    time.sleep(0.01)
    write([7.0, 8.0, 9.0])
    assert [r["value"] for r in load_results(path)[0]] == [7.0, 8.0, 9.0]


def test_local_cluster_equals_in_process_bit_for_bit(tmp_path):
    spec = _spec()
    local = run_study(spec, tmp_path / "local", progress=False)
    dist = run_study(spec, tmp_path / "dist", workers=2, progress=False)
    a, _ = load_results(local["path"])
    b, meta = load_results(dist["path"])
    assert len(a) == 9 and local["errors"] == 0
    assert _numbers(a) == _numbers(b)  # bit for bit
    assert len({r["worker"] for r in b}) == 2 and "LocalCluster" in meta["workers"]
    assert all(np.isfinite(r["err_ngan2005"]) and np.isfinite(r["flip"]) for r in a)


def test_a_raising_task_is_recorded_and_the_study_goes_on(tmp_path, monkeypatch):
    spec = _spec(models=("blinn",), materials=MATERIALS[:2])
    monkeypatch.setenv("SHADELAB_STUDY_FAIL", "fit|blinn|chrome|ngan2005")
    out = run_study(spec, tmp_path, progress=False)
    rows, _ = load_results(out["path"])
    bad = [r for r in rows if r["error"]]
    assert out["errors"] == 1 and [r["id"] for r in bad] == ["fit|blinn|chrome|ngan2005"]
    assert "SHADELAB_STUDY_FAIL" in bad[0]["error"] and np.isnan(bad[0]["err_ngan2005"])
    assert np.isfinite([r["err_ngan2005"] for r in rows if not r["error"]]).all()


def test_sigkill_then_rerun_resumes_without_loss_or_repetition(tmp_path):
    out = tmp_path / "run"
    args = [sys.executable, "-m", "shadelab.surfaces.cli", "study", "-o", str(out), "--models", "phong,blinn,ward",
            "--materials", ",".join(MATERIALS), "--losses", "ngan2005", "--starts", "2", "--max-nfev", "8",
            "--samples", "5,4,3", "--image", "12", "--no-cost", "--quiet"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = Journal(out)
    deadline = time.time() + 240
    # polled often: on a fast machine the nine small tasks finish within a fraction of a second
    while time.time() < deadline and len(journal.rows()) < 3 and proc.poll() is None:
        time.sleep(0.005)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = [r["id"] for r in journal.rows()]
    assert 3 <= len(before) < 9
    rerun = subprocess.run(args, capture_output=True, text=True, timeout=400)
    assert rerun.returncode == 0, rerun.stderr
    lines = [json.loads(x)["id"] for x in journal.path.read_text().splitlines() if x.strip()]
    assert len(lines) == len(set(lines)) == 9  # each task once
    assert lines[:len(before)] == before
    assert f"{9 - len(before)} tasks run, {len(before)} already done" in rerun.stdout


def test_the_study_figures_are_cached_by_what_they_are_drawn_from(tmp_path, monkeypatch):
    from shadelab.analysis.study import summary as S

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    calls = []

    def draw(tag):
        calls.append(tag)
        return f"png {tag}".encode()

    rows = [{"model": "blinn", "material": "a", "error": ""}]
    key = S._figures_key(rows)
    assert S._cached_png(key, "heatmap-x", lambda: draw(1)) == b"png 1"
    assert S._cached_png(key, "heatmap-x", lambda: draw(2)) == b"png 1"  # from the cache, not drawn
    assert calls == [1]
    other = S._figures_key([{**rows[0], "material": "b"}])  # other rows: another key, drawn anew
    assert other != key and S._cached_png(other, "heatmap-x", lambda: draw(3)) == b"png 3"
    assert sorted(p.name for p in (tmp_path / "shadelab" / "figures").iterdir()) == sorted(
        [f"study-{key}-heatmap-x.png", f"study-{other}-heatmap-x.png"])
    # an unwritable cache is skipped: the figure is still drawn and returned
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))
    (tmp_path / "file").write_text("not a folder")
    assert S._cached_png(key, "heatmap-x", lambda: draw(4)) == b"png 4"
