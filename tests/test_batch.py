"""hand-ocp batch: whole studies on Dask (a LocalCluster, and an explicitly started scheduler and
worker in separate processes, as on a cluster); resumable; a broken trial does not stop the others."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hand_ocp import batch, io
from hand_ocp.reports import motions

PY = sys.executable


def _trial(hand, path, frames=30, closure=0.3, rate=50.0):
    t = np.arange(frames) / rate
    model = hand.pinocchio_model
    q, _v, _a = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t, closure=closure)
    io.write_storage(path, t, {n: np.degrees(q[:, j]) for j, n in enumerate(hand.joint_names)}, in_degrees=True)
    return path


@pytest.fixture()
def study(hand, tmp_path):
    """Two subjects: s1 with one trial, s2 with one trial and one broken file."""
    (tmp_path / "in" / "s1").mkdir(parents=True)
    (tmp_path / "in" / "s2").mkdir()
    _trial(hand, tmp_path / "in" / "s1" / "grasp.mot")
    _trial(hand, tmp_path / "in" / "s2" / "grasp.mot", closure=0.4)
    (tmp_path / "in" / "s2" / "broken.mot").write_text("broken\nendheader\ntime\tindex_mcp_flex\n0\tx\n")
    return tmp_path


def test_inputs_are_read_and_checked(study):
    trials = batch.read_input(study / "in")
    assert [t.id for t in trials] == ["s1/grasp", "s2/broken", "s2/grasp"]
    (study / "m.csv").write_text("trial,subject,hand_length_mm\nin/s1/grasp.mot,A,190\nin/s2/grasp.mot,B,\n")
    rows = batch.read_input(study / "m.csv")
    assert [(t.id, t.hand_length_mm) for t in rows] == [("A/grasp", 190.0), ("B/grasp", None)]
    (study / "m.toml").write_text('[[trial]]\npath = "in/s1/grasp.mot"\nsubject = "A"\n')
    assert [t.id for t in batch.read_input(study / "m.toml")] == ["A/grasp"]
    for text, message in (("trial\nin/none.mot\n", "does not exist"), ("trial,subject\nin/s1/grasp.mot,A\nin/s2/grasp.mot,A\n", "same output folder"),
                          ("trial,hand_length_mm\nin/s1/grasp.mot,-3\n", "positive number"), ("subject\nA\n", "'trial' column")):  # fmt: skip
        (study / "bad.csv").write_text(text)
        with pytest.raises(ValueError, match=message):
            batch.read_input(study / "bad.csv")


def test_a_study_runs_on_a_local_cluster_and_resumes(study):
    out = study / "out"
    rows = batch.run(study / "in", out, workers=2)
    status = {r["trial"]: r["status"] for r in rows}
    assert status == {"s1/grasp": "ok", "s2/broken": "failed", "s2/grasp": "ok"}
    broken = next(r for r in rows if r["trial"] == "s2/broken")
    assert "MotionFileError" in broken["error"] and "not numeric" in broken["error"]
    for trial in ("s1/grasp", "s2/grasp"):
        record = json.loads((out / trial / "done.json").read_text())
        assert record["frames"] == record["converged"] == 30 and (out / trial / "activations_activation.sto").exists()
    assert (out / "summary.csv").read_text().splitlines()[0] == ",".join(batch.SUMMARY_FIELDS)
    again = {r["trial"]: r["status"] for r in batch.run(study / "in", out, workers=1)}
    assert again == {"s1/grasp": "skipped", "s2/broken": "failed", "s2/grasp": "skipped"}
    _trial(batch.worker_hand(), study / "in" / "s1" / "grasp.mot", closure=0.5)  # a changed input runs again
    assert {r["trial"]: r["status"] for r in batch.run(study / "in", out, workers=1)}["s1/grasp"] == "ok"


def test_a_killed_batch_redoes_only_the_unfinished_trials(hand, tmp_path):
    (tmp_path / "in").mkdir()
    for k in range(4):
        _trial(hand, tmp_path / "in" / f"t{k}.mot", frames=60, closure=0.2 + 0.1 * k)
    out = tmp_path / "out"
    cmd = [PY, "-m", "hand_ocp.cli", "batch", str(tmp_path / "in"), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not list(out.glob("*/done.json")):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # the command and its cluster, mid-study
    proc.wait()
    finished = sorted(p.parent.name for p in out.glob("*/done.json"))
    assert finished and len(finished) < 4, finished
    assert not (out / "summary.csv").exists()
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    status = dict(re.findall(r"^batch: \d+/\d+ (\S+): (\w+)", rerun.stderr, flags=re.M))
    assert {k for k, v in status.items() if v == "skipped"} == set(finished)
    assert {k for k, v in status.items() if v == "ok"} == {f"t{k}" for k in range(4)} - set(finished)


def test_batch_against_an_explicit_scheduler_and_worker(study):
    """A dask.distributed scheduler and worker started as separate processes on localhost."""
    file = study / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    scheduler = subprocess.Popen([PY, "-m", "distributed.cli.dask_scheduler", "--scheduler-file", str(file), "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        worker = subprocess.Popen([PY, "-m", "distributed.cli.dask_worker", "--scheduler-file", str(file), "--nworkers", "1", "--nthreads", "1",
                                   "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)  # fmt: skip
        (study / "in" / "s2" / "broken.mot").unlink()
        run = subprocess.run([PY, "-m", "hand_ocp.cli", "batch", str(study / "in"), "--out", str(study / "out"), "--scheduler", address],
                             capture_output=True, text=True, timeout=600)  # fmt: skip
        assert run.returncode == 0, run.stderr[-2000:]
        assert "s1/grasp: ok" in run.stderr and "s2/grasp: ok" in run.stderr
        assert Path(study / "out" / "s2" / "grasp" / "done.json").exists()
    finally:
        for p in (worker, scheduler):
            if p is not None:
                p.terminate()
                p.wait(timeout=30)


def test_batch_exit_code_names_the_failed_trials(study):
    run = subprocess.run([PY, "-m", "hand_ocp.cli", "batch", str(study / "in"), "--out", str(study / "out"), "--workers", "1"],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert run.returncode == 2 and "1 trial(s) failed (s2/broken)" in run.stderr
    assert "s1/grasp" in run.stdout and "failed" in run.stdout


def _arm_trial(arm, path, frames=30, rate=50.0):
    """A motion of an imported arm model: both coordinates swept inside their ranges."""
    t = np.arange(frames) / rate
    lo, hi = arm.pinocchio_model.lowerPositionLimit, arm.pinocchio_model.upperPositionLimit
    q = lo + (hi - lo) * (0.3 + 0.2 * np.sin(2 * np.pi * t)[:, None])
    io.write_storage(path, t, {n: np.degrees(q[:, j]) for j, n in enumerate(arm.joint_names)}, in_degrees=True)
    return path


def _sto_columns(path):
    lines = Path(path).read_text().splitlines()
    return lines[lines.index("endheader") + 1].split("\t")[1:]


def test_a_manifest_gives_each_trial_its_model_and_options(hand, tmp_path):
    """A CSV manifest with three trials on three models: the generated hand, an OpenSim model
    (``model``, with ``mode = trajectory``) and the same model as URDF + muscle file (``urdf``,
    ``muscles``, with ``dofs``). Each trial's outputs name its model's muscles and DoFs and its
    record its model files and options; a changed model file reruns its trials only; a manifest
    naming two models, half a user model or a non-OpenSim ``model`` is refused with the reason."""
    from hand_ocp import Hand, osim
    from hand_ocp.reports import export

    (tmp_path / "models").mkdir()
    arm_file = tmp_path / "models" / "arm.osim"
    arm_file.write_text((Path(__file__).parent / "data" / "osim" / "arm26_single_wraps.osim").read_text())
    export.write_osim_import(osim.read(arm_file), arm_file, tmp_path / "imported")
    arm = Hand.from_osim(arm_file)
    _trial(hand, tmp_path / "hand.mot")
    _arm_trial(arm, tmp_path / "arm.mot")
    manifest = tmp_path / "study.csv"
    manifest.write_text("trial,subject,model,urdf,muscles,mode,dofs\nhand.mot,A,,,,,\narm.mot,B,models/arm.osim,,,trajectory,\n"
                        "arm.mot,C,,imported/model.urdf,imported/muscles.toml,,r_elbow_flex\n")  # fmt: skip
    out = tmp_path / "out"
    rows = {r["trial"]: r for r in batch.run(manifest, out, workers=1)}
    assert {k: r["status"] for k, r in rows.items()} == {"A/hand": "ok", "B/arm": "ok", "C/arm": "ok"}, rows
    records = {k: json.loads((out / k / "done.json").read_text()) for k in rows}
    assert records["A/hand"]["model"]["model_files"] == [] and records["A/hand"]["options"] == {}
    assert records["B/arm"]["model"]["model_files"] == [arm_file.resolve().as_posix()] and records["B/arm"]["options"] == {"mode": "trajectory"}
    assert [Path(f).name for f in records["C/arm"]["model"]["model_files"]] == ["model.urdf", "muscles.toml"]
    assert records["C/arm"]["options"] == {"dofs": ["r_elbow_flex"]}
    assert set(_sto_columns(out / "B/arm" / "activations_activation.sto")) == set(arm.path_names)
    assert set(_sto_columns(out / "A/hand" / "activations_activation.sto")) == set(hand.path_names)
    assert _sto_columns(out / "C/arm" / "activations_reserve.sto") == ["r_elbow_flex_reserve"]
    assert len(_sto_columns(out / "B/arm" / "activations_reserve.sto")) == 2
    assert {r["trial"]: r["status"] for r in batch.run(manifest, out, workers=1)} == {"A/hand": "skipped", "B/arm": "skipped", "C/arm": "skipped"}
    text = arm_file.read_text()
    arm_file.write_text(text.replace("<max_isometric_force>", "<max_isometric_force>1", 1))  # a stronger first muscle
    assert {r["trial"]: r["status"] for r in batch.run(manifest, out, workers=1)} == {"A/hand": "skipped", "B/arm": "ok", "C/arm": "skipped"}
    for text, message in (("trial,model,hand_length_mm\narm.mot,models/arm.osim,190\n", "give one model"),
                          ("trial,urdf\narm.mot,imported/model.urdf\n", "needs both urdf and muscles"),
                          ("trial,model\narm.mot,imported/model.urdf\n", "must be an OpenSim .osim"),
                          ("trial,mode\narm.mot,fast\n", "mode must be frame or trajectory")):  # fmt: skip
        manifest.write_text(text)
        with pytest.raises(ValueError, match=message):
            batch.read_input(manifest)
    (tmp_path / "study.toml").write_text('[[trial]]\npath = "arm.mot"\nmodel = "models/arm.osim"\ndofs = ["r_elbow_flex"]\n[[trial]]\npath = "hand.mot"\ndofs = 3\n')
    with pytest.raises(ValueError, match="dofs must be DoF names"):
        batch.read_input(tmp_path / "study.toml")


def test_batch_osim_runs_the_folders_trials_on_that_model(tmp_path):
    """``hand-ocp batch FOLDER --osim MODEL.osim``: every trial on the OpenSim model."""
    from hand_ocp import Hand

    model = Path(__file__).parent / "data" / "osim" / "arm26_single_wraps.osim"
    arm = Hand.from_osim(model)
    (tmp_path / "in").mkdir()
    _arm_trial(arm, tmp_path / "in" / "sweep.mot")
    run = subprocess.run([PY, "-m", "hand_ocp.cli", "batch", str(tmp_path / "in"), "--out", str(tmp_path / "out"), "--workers", "1", "--osim", str(model)],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert "sweep: ok" in run.stderr
    assert set(_sto_columns(tmp_path / "out" / "sweep" / "activations_activation.sto")) == set(arm.path_names)
    half = subprocess.run([PY, "-m", "hand_ocp.cli", "batch", str(tmp_path / "in"), "--out", str(tmp_path / "out"), "--urdf", "x.urdf"],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert half.returncode != 0 and "--urdf with --muscles" in half.stderr
