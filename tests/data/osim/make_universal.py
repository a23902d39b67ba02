"""Make ``universal.osim`` with OpenSim's API and OpenSim 4.6's numbers for it
(``universal_reference.json``).

Run with OpenSim's Python package in its own environment (see
``make_single_wraps_reference.py``)::

    /tmp/osim/bin/python tests/data/osim/make_universal.py

A shoulder-and-elbow chain written by OpenSim itself (``Model.printToXML``):

* ``shoulder`` (``UniversalJoint``, ground to ``arm``): rotation about the joint frames' x
  axis, then about the new y axis (Simbody's ``MobilizedBody::Universal``); offset parent and
  child frames, both rotated;
* ``elbow`` (``PinJoint``, ``arm`` to ``forearm``), offset frames;
* three muscles over the chain with via points, two of them crossing both joints.

The reference (``make_custom_joints.reference``): lengths and ``-dl/dq`` (central
differences, h = 1e-6) at 200 seeded postures, inverse dynamics (gravity on, muscles off) at 5
seeded states.
"""

import json
from pathlib import Path

import opensim as osim
from make_custom_joints import reference

HERE = Path(__file__).parent


def build():
    m = osim.Model()
    m.setName("universal")
    m.setGravity(osim.Vec3(0, -9.80665, 0))
    arm = osim.Body("arm", 1.9, osim.Vec3(0.01, -0.15, 0.005), osim.Inertia(0.012, 0.002, 0.011, 0.0003, -0.0001, 0.0002))
    forearm = osim.Body("forearm", 1.1, osim.Vec3(0.0, -0.12, 0.01), osim.Inertia(0.006, 0.001, 0.0055))
    for b in (arm, forearm):
        m.addBody(b)
    shoulder = osim.UniversalJoint("shoulder", m.getGround(), osim.Vec3(0.02, 0.3, -0.01), osim.Vec3(0.2, -0.1, 0.3),
                                   arm, osim.Vec3(0.0, 0.01, 0.002), osim.Vec3(0.05, 0.1, -0.05))
    elbow = osim.PinJoint("elbow", arm, osim.Vec3(0.005, -0.29, 0.01), osim.Vec3(0.0, 0.1, 0.0),
                          forearm, osim.Vec3(0.0, 0.0, 0.0), osim.Vec3(0.0, 0.0, 0.0))
    for j in (shoulder, elbow):
        m.addJoint(j)
    ranges = {"shoulder_coord_0": (-1.0, 1.2), "shoulder_coord_1": (-0.8, 0.9), "elbow_coord_0": (0.0, 2.2)}
    for name, (lo, hi) in ranges.items():
        c = m.updCoordinateSet().get(name)
        c.setRangeMin(lo)
        c.setRangeMax(hi)
    paths = {
        "flexor": [("ground", (0.05, 0.32, 0.03)), ("arm", (0.03, -0.1, 0.02)), ("arm", (0.035, -0.25, 0.015)), ("forearm", (0.02, -0.05, 0.01))],
        "extensor": [("ground", (-0.04, 0.31, -0.02)), ("arm", (-0.025, -0.15, -0.01)), ("forearm", (-0.02, 0.02, 0.0))],
        "abductor": [("ground", (0.0, 0.35, 0.06)), ("arm", (0.01, -0.05, 0.035))],
    }
    for name, points in paths.items():
        mus = osim.Thelen2003Muscle(name, 300.0, 0.12, 0.15, 0.05)
        for k, (body, loc) in enumerate(points):
            mus.addNewPathPoint(f"{name}-P{k + 1}", m.getGround() if body == "ground" else (arm if body == "arm" else forearm), osim.Vec3(*loc))
        m.addForce(mus)
    m.finalizeConnections()
    return m


def main():
    path = HERE / "universal.osim"
    build().printToXML(str(path))
    (HERE / "universal_reference.json").write_text(json.dumps(reference(path, 20261219)))
    print("wrote", path, "and universal_reference.json")


if __name__ == "__main__":
    main()
