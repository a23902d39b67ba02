"""Fault injection: damaged cache artefacts, Ctrl-C at three stages, read-only and colliding
outputs. Each case runs the real command line in its own process, as a user would."""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hand_ocp import io
from hand_ocp.reports import motions
from hand_ocp.symbolic import bridge
from conftest import HINGE_URDF

HAND_OCP = str(Path(sys.executable).with_name("hand-ocp"))


def _run(args, env=None, timeout=600):
    return subprocess.run([HAND_OCP, *args], capture_output=True, text=True, timeout=timeout, env={**os.environ, **(env or {})})


@pytest.fixture(scope="module")
def cache(tmp_path_factory, hand):
    """A private cache holding a copy of the (sealed) compiled bridge, so that damaging it
    cannot touch the suite's own cache."""
    hand.inverse_dynamics_fun()  # the suite's bridge exists and is sealed
    root = tmp_path_factory.mktemp("cache")
    exe = bridge.executable()
    shutil.copytree(exe.parent, root / exe.parent.name)
    return root


# -- damaged cache artefacts --------------------------------------------------------------
HINGE_SCRIPT = """
import sys
import numpy as np
from hand_ocp import Hand
hand = Hand.from_urdf(sys.argv[1], passive="none")
f = hand.gravity_fun(compiled=True)
print(float(f(np.array([0.3]))), hand.inverse_dynamics([0.3], [0.0], [1.0])[0])
"""


def _hinge_run(tmp_path, cache):
    urdf = tmp_path / "hinge.urdf"
    urdf.write_text(HINGE_URDF)
    return subprocess.run([sys.executable, "-c", HINGE_SCRIPT, str(urdf)], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "HAND_OCP_CACHE": str(cache)})  # fmt: skip


def _truncate(path, keep=0.5):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


@pytest.mark.parametrize("artefact", ["rnea.casadi", "body_frames.txt", "compiled .so"])
def test_a_damaged_cache_artefact_is_rebuilt_once(tmp_path, cache, artefact):
    first = _hinge_run(tmp_path, cache)
    assert first.returncode == 0, first.stderr[-2000:]
    if artefact == "compiled .so":
        target = next(cache.glob("codegen-gravity-*/gravity.so"))
    else:
        target = next(p for p in cache.glob("functions-*") if p.is_dir() and (p / "body_frames.txt").read_text().split() == ["base", "arm"]) / artefact
    if artefact == "body_frames.txt":
        target.write_text("")
    else:
        _truncate(target)
    second = _hinge_run(tmp_path, cache)
    assert second.returncode == 0, second.stderr[-2000:]  # not a traceback, not a bus error (exit 135)
    assert "damaged or unsealed (checksum mismatch); rebuilding it once" in second.stderr
    assert second.stdout == first.stdout  # the same numbers after the rebuild
    third = _hinge_run(tmp_path, cache)
    assert "rebuilding" not in third.stderr  # rebuilt once, then trusted


def test_a_truncated_bridge_is_rebuilt(tmp_path, cache):
    """The compiled bridge itself (a 2-minute rebuild): truncated, it is recompiled, not run."""
    exe = next(cache.glob("bridge-*/bridge"))
    _truncate(exe, 0.3)
    result = _run(["info"], env={"HAND_OCP_CACHE": str(cache)}, timeout=900)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "the symbolic bridge: the cached copy" in result.stderr and "rebuilding it once" in result.stderr


# -- Ctrl-C --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def long_inputs(tmp_path_factory, hand):
    """A 4000-frame motion and 400 frames of markers: long enough to interrupt each stage."""
    root = tmp_path_factory.mktemp("long")
    t = np.arange(4000) / 100.0
    motion = io.write_storage(root / "long.mot", t, {"index_mcp_flex": 40 * np.sin(2 * t) + 40, "middle_pip_flex": 30 * np.sin(3 * t) + 40}, in_degrees=True)
    q, _, _ = motions.grasp_release(hand.joint_names, hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit, np.arange(400) / 100.0)
    markers = hand.synthesize_markers(q, rate=100.0, noise=0.0005)
    trc = io.write_trc(root / "long.trc", markers.names, markers.positions, 100.0)
    return {"motion": motion, "markers": trc}


def _interrupt(args, started):
    """Start the command, send SIGINT once ``started(stderr so far)`` holds; return the exit code,
    stderr and the seconds from the signal to the exit."""
    process = subprocess.Popen([HAND_OCP, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(iter(process.stderr.readline, "")), daemon=True)
    reader.start()
    deadline = time.monotonic() + 300
    sent = None
    while time.monotonic() < deadline and process.poll() is None:
        if started("".join(lines)):
            time.sleep(1.0)  # well inside the stage
            process.send_signal(signal.SIGINT)
            sent = time.monotonic()
            break
        time.sleep(0.05)
    process.wait(timeout=120)
    seconds = time.monotonic() - sent if sent is not None else float("nan")
    reader.join(timeout=10)
    process.stderr.close()
    return process.returncode, "".join(lines), seconds


@pytest.mark.parametrize("stage", ["kinematics", "activations", "trajectory", "pipeline"])
def test_ctrl_c_stops_the_run_and_leaves_no_partial_set(tmp_path, long_inputs, stage):
    """Exit 130, no partial output; in trajectory mode (4000 frames: 160 blocks of 25 frames,
    about 3200 IPOPT iterations, several seconds) within 2 s of the signal: the blocks not yet
    started are cancelled (``Executor.map`` does it when its results are abandoned), not solved
    (measured 0.15 s; 4.5 s with the blocks submitted one by one and left to run)."""
    out = tmp_path / "run"
    if stage == "kinematics":
        args, started = ["kinematics", "--markers", str(long_inputs["markers"]), "--mode", "frame", "--out", str(out) + ".mot"], lambda e: "marker IK" in e
    elif stage == "activations":
        args, started = ["activations", "--motion", str(long_inputs["motion"]), "--out", str(out)], lambda e: "static optimisation" in e
    elif stage == "trajectory":  # signalled once the blocks are being solved (IPOPT's iterations are reported)
        args, started = ["activations", "--motion", str(long_inputs["motion"]), "--out", str(out), "--mode", "trajectory"], lambda e: "IPOPT iteration 20" in e
    else:
        args, started = ["pipeline", "--motion", str(long_inputs["motion"]), "--out", str(out)], lambda e: "-> activation estimation" in e
    code, err, seconds = _interrupt(args, started)
    assert code == 130, err[-2000:]
    if stage == "trajectory":
        assert seconds < 2.0, f"{seconds:.1f} s from the signal to the exit"
    assert "hand-ocp: interrupted" in err
    leftovers = [p.name for p in tmp_path.rglob("*")]
    assert not [n for n in leftovers if "tmp" in n or n.endswith("manifest.json")], leftovers
    assert not out.exists() and not Path(str(out) + ".mot").exists()


# -- read-only and colliding outputs -------------------------------------------------------
def _short_motion(tmp_path):
    t = np.linspace(0, 0.5, 24)
    return io.write_storage(tmp_path / "mcp.mot", t, {"index_mcp_flex": 40 * np.sin(4 * t) + 40}, in_degrees=True)


def test_a_read_only_output_folder_is_one_line(tmp_path):
    """A folder without write permission (for root, which writes through permission bits, a
    folder in the read-only /proc file system)."""
    if os.geteuid() == 0:
        readonly = Path("/proc/self/hand_ocp_outputs")
    else:
        readonly = tmp_path / "ro"
        readonly.mkdir()
        readonly.chmod(0o500)
    result = _run(["activations", "--motion", str(_short_motion(tmp_path)), "--dofs", "index_mcp_flex", "--out", str(readonly / "so")])
    last = result.stderr.strip().splitlines()[-1]
    assert result.returncode == 2 and last.startswith("hand-ocp: error:") and "Traceback" not in result.stderr


def test_an_unwritable_output_is_one_line(tmp_path):
    """Writing into a path whose parent is a file fails for root too."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = _run(["activations", "--motion", str(_short_motion(tmp_path)), "--dofs", "index_mcp_flex", "--out", str(blocker / "so")])
    last = result.stderr.strip().splitlines()[-1]
    assert result.returncode == 2 and last.startswith(f"hand-ocp: error: {blocker}") and "Traceback" not in result.stderr


def test_outputs_named_from_the_full_out_never_collide(tmp_path):
    motion = _short_motion(tmp_path)
    for trial in ("S01.trial1", "S01.trial2"):
        result = _run(["activations", "--motion", str(motion), "--dofs", "index_mcp_flex", "--out", str(tmp_path / trial)])
        assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("S01"))
    assert names == sorted(f"S01.trial{k}_{s}" for k in (1, 2) for s in ("activation.sto", "force.sto", "reserve.sto", "manifest.json"))
    manifest = json.loads((tmp_path / "S01.trial2_manifest.json").read_text())
    assert manifest["complete"] and manifest["frames"]["failed"] == [] and manifest["inputs"]["motion"]["sha256"]


def test_a_rerun_replaces_the_whole_set(tmp_path, hand):
    """Thesis-method extras of an earlier run do not survive an optimal rerun into the same stem."""
    q, _, _ = motions.grasp_release(hand.joint_names, hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit, np.linspace(0, 1, 12))
    markers = hand.synthesize_markers(q, rate=100.0)
    trc = io.write_trc(tmp_path / "m.trc", markers.names, markers.positions, 100.0)
    out = tmp_path / "k.mot"
    assert _run(["kinematics", "--markers", str(trc), "--method", "thesis", "--out", str(out)]).returncode == 0
    assert (tmp_path / "k_surface_angles.mot").exists() and (tmp_path / "k_centres.csv").exists()
    assert _run(["kinematics", "--markers", str(trc), "--out", str(out)]).returncode == 0
    assert not (tmp_path / "k_surface_angles.mot").exists() and not (tmp_path / "k_centres.csv").exists()
    manifest = json.loads((tmp_path / "k_manifest.json").read_text())
    assert set(manifest["outputs"]) == {"k.mot", "k_marker_error.sto"}


def test_the_pipeline_never_replaces_a_foreign_folder(tmp_path):
    """The pipeline replaces its output folder whole; a folder that is not one of its own is refused, untouched."""
    mine = tmp_path / "results"
    mine.mkdir()
    (mine / "thesis.docx").write_text("do not delete")
    result = _run(["pipeline", "--motion", str(_short_motion(tmp_path)), "--dofs", "index_mcp_flex", "--out", str(mine)])
    assert result.returncode == 2 and "is not a hand-ocp pipeline output folder" in result.stderr
    assert (mine / "thesis.docx").read_text() == "do not delete"
    out = tmp_path / "run"
    for _ in range(2):  # a new folder, then a rerun into its own folder
        result = _run(["pipeline", "--motion", str(_short_motion(tmp_path)), "--dofs", "index_mcp_flex", "--out", str(out)])
        assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads((out / "manifest.json").read_text())["complete"]


def test_an_interrupted_export_never_looks_complete(tmp_path, monkeypatch):
    """export-functions replaces its files one by one (the folder may hold the user's own
    files): the old manifest goes first, so a move that fails half-way leaves no manifest, no
    temporary folder, and the user's file untouched. Before: the old manifest stayed beside a
    mix of old and new files."""
    from conftest import hinge_urdf

    from hand_ocp.cli import main
    from hand_ocp.reports import export

    urdf = hinge_urdf(tmp_path)
    muscles = tmp_path / "m.toml"
    muscles.write_text(
        'format = "hand_ocp.muscles"\nversion = 1\n[reference_lengths]\narm = 0.05\n[[paths]]\nname = "M"\nmuscle = "M"\nrole = "flexor"\n'
        'points = [ { body = "base", position = [-0.03, 0.01, 0.0] }, { body = "arm", scaled = [0.4, 0.2, 0.0] } ]\n'
    )
    out = tmp_path / "ex"
    args = ["export-functions", "--out", str(out), "--urdf", str(urdf), "--muscles", str(muscles)]
    assert main(args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert all(io.file_sha256(out / name) == digest for name, digest in manifest["sha256"].items())
    (out / "notes.txt").write_text("mine")
    moved = []

    def failing_move(src, dst):
        if moved:
            raise OSError("disk full")
        moved.append(dst)
        return shutil.move(src, dst)

    monkeypatch.setattr(export.shutil, "move", failing_move)
    assert main(args) == 2
    assert not (out / "manifest.json").exists()
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == []
