"""Make ``arm26_ik_markers.trc`` and OpenSim 4.6's inverse kinematics of it (``arm26_ik_reference.json``).

Run with OpenSim's Python package, in its own environment (never in one process with
CasADi, whose bundled libcasadi clashes with OpenSim's)::

    python -m venv /tmp/osim && /tmp/osim/bin/pip install opensim==4.6 numpy
    /tmp/osim/bin/python tests/data/osim/make_ik_reference.py

arm26's three markers (``r_acromion`` on the base, ``r_humerus_epicondyle``,
``r_radius_styloid``) are placed by OpenSim over 2 s of a shoulder-elbow motion at 50 Hz
inside the coordinate ranges (``Marker.getLocationInGround``), then each coordinate of each
marker gets a seeded normal error of 2 mm; the noisy markers are written as a TRC (mm) by
OpenSim's own ``TRCFileAdapter``. OpenSim's ``InverseKinematicsTool`` (every marker weight 1,
accuracy 1e-10) solves them; its ``.mot`` (degrees) is converted to radians here, once.
The JSON holds the true coordinates, the noise-free marker positions (m) and OpenSim's IK.
"""

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import opensim

HERE = Path(__file__).parent
SOURCE = HERE.parents[2] / "hand_ocp" / "data" / "osim" / "arm26.osim"
RATE, T, NOISE = 50.0, 100, 0.002  # Hz, frames, m


def motion(t):
    """Shoulder elevation and elbow flexion, rad: inside [-1.57, 3.14] and [0, 2.27]."""
    return np.stack([0.4 + 0.6 * np.sin(np.pi * t), 1.1 + 0.8 * np.sin(2 * np.pi * t + 0.5)], axis=1)


def main():
    model = opensim.Model(str(SOURCE))
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(i) for i in range(model.getCoordinateSet().getSize())]
    markers = [model.getMarkerSet().get(i) for i in range(model.getMarkerSet().getSize())]
    t = np.arange(T) / RATE
    q = motion(t)
    X = np.zeros((T, len(markers), 3))
    for k in range(T):
        for c, value in zip(coords, q[k]):
            c.setValue(state, float(value), False)
        model.realizePosition(state)
        X[k] = [m.getLocationInGround(state).to_numpy() for m in markers]
    noisy = X + np.random.default_rng(20261220).normal(0.0, NOISE, X.shape)
    table = opensim.TimeSeriesTableVec3()
    table.setColumnLabels([m.getName() for m in markers])
    for k in range(T):
        table.appendRow(float(t[k]), opensim.RowVectorVec3([opensim.Vec3(*(1e3 * noisy[k, i])) for i in range(len(markers))]))
    for key, value in (("DataRate", str(RATE)), ("CameraRate", str(RATE)), ("Units", "mm")):
        table.addTableMetaDataString(key, value)
    trc = HERE / "arm26_ik_markers.trc"
    cwd = os.getcwd()
    os.chdir(HERE)  # the TRC's header names the path it was written to: a bare file name
    try:
        opensim.TRCFileAdapter().write(table, trc.name)
    finally:
        os.chdir(cwd)

    tool = opensim.InverseKinematicsTool()
    tool.setModel(model)
    tool.setMarkerDataFileName(str(trc))
    tool.setStartTime(float(t[0]))
    tool.setEndTime(float(t[-1]))
    tool.set_accuracy(1e-10)
    for m in markers:
        task = opensim.IKMarkerTask()
        task.setName(m.getName())
        task.setApply(True)
        task.setWeight(1.0)
        tool.getIKTaskSet().cloneAndAppend(task)
    with tempfile.TemporaryDirectory() as tmp:
        mot = Path(tmp) / "ik.mot"
        tool.setOutputMotionFileName(str(mot))
        tool.set_results_directory(tmp)
        if not tool.run():
            raise SystemExit("OpenSim's inverse kinematics failed")
        result = opensim.TimeSeriesTable(str(mot))
        degrees = result.getTableMetaDataAsString("inDegrees").strip().lower() == "yes"
        q_ik = np.array([result.getDependentColumn(c.getName()).to_numpy() for c in coords]).T
    if degrees:
        q_ik = np.radians(q_ik)
    out = {
        "source": f"OpenSim {opensim.__version__}, {SOURCE.name}, InverseKinematicsTool (accuracy 1e-10, marker weights 1)",
        "coordinates": [c.getName() for c in coords],
        "markers": [m.getName() for m in markers],
        "rate_hz": RATE,
        "noise_m": NOISE,
        "t_s": t.tolist(),
        "q_true_rad": q.tolist(),
        "markers_true_m": X.tolist(),
        "q_opensim_ik_rad": q_ik.tolist(),
    }
    (HERE / "arm26_ik_reference.json").write_text(json.dumps(out))
    print("wrote", trc.name, "and arm26_ik_reference.json; max |q_ik - q_true|", np.abs(q_ik - q).max(), "rad")


if __name__ == "__main__":
    main()
