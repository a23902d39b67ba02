"""Make ``universal.osim``, ``joints.osim`` and ``planar.osim`` with OpenSim's API, and OpenSim
4.6's numbers for them (``<name>_reference.json``).

Run with OpenSim's Python package in its own environment (see
``make_single_wraps_reference.py``)::

    /tmp/osim/bin/python tests/data/osim/make_joints.py

Chains written by OpenSim itself (``Model.printToXML``) through the joint types that map to
revolute and prismatic URDF joints with ``q' = u``:

* ``universal.osim``: ``shoulder`` (``UniversalJoint``, ground to ``arm``): rotation about the
  joint frames' x axis, then about the new y axis (Simbody's ``MobilizedBody::Universal``),
  rotated offset parent and child frames; ``elbow`` (``PinJoint``, ``arm`` to ``forearm``);
  three muscles with via points, two of them crossing both joints;
* ``joints.osim``: ``root`` (``GimbalJoint``, ground to ``trunk``): body-fixed x-y-z rotations
  (Simbody's ``MobilizedBody::Gimbal``); ``slide`` (``SliderJoint``, ``trunk`` to
  ``carriage``): translation along the joint frames' x axis; ``tip`` (``PinJoint``); rotated
  offset frames; three muscles over the chain with via points;
* ``planar.osim``: ``planar`` (``PlanarJoint``, ground to ``plate``): rotation about the joint
  frames' z axis and translations along the parent joint frame's x and y (Simbody's
  ``MobilizedBody::Planar``, coordinates in that order), rotated offset frames; ``hinge``
  (``PinJoint``); two muscles.

The references (``make_custom_joints.reference``): lengths and ``-dl/dq`` (central
differences, h = 1e-6) at 200 seeded postures, inverse dynamics (gravity on, muscles off) at 5
seeded states.
"""

import json
from pathlib import Path

import opensim as osim
from make_custom_joints import reference

HERE = Path(__file__).parent


def _model(name, bodies, joints, ranges, paths, parameters):
    """Model ``name``: ``bodies`` (name -> Body), the joints ``joints(ground, bodies)`` gives, the
    coordinate ``ranges``, and a Thelen2003Muscle (max force, optimal fibre length, tendon slack,
    pennation: ``parameters``) along each of ``paths`` (name -> [(body or "ground", point)])."""
    m = osim.Model()
    m.setName(name)
    m.setGravity(osim.Vec3(0, -9.80665, 0))
    for b in bodies.values():
        m.addBody(b)
    for j in joints(m.getGround(), bodies):
        m.addJoint(j)
    for coordinate, (lo, hi) in ranges.items():
        c = m.updCoordinateSet().get(coordinate)
        c.setRangeMin(lo)
        c.setRangeMax(hi)
    for muscle, points in paths.items():
        mus = osim.Thelen2003Muscle(muscle, *parameters)
        for k, (body, loc) in enumerate(points):
            mus.addNewPathPoint(f"{muscle}-P{k + 1}", m.getGround() if body == "ground" else bodies[body], osim.Vec3(*loc))
        m.addForce(mus)
    m.finalizeConnections()
    return m


def build_universal():
    bodies = {"arm": osim.Body("arm", 1.9, osim.Vec3(0.01, -0.15, 0.005), osim.Inertia(0.012, 0.002, 0.011, 0.0003, -0.0001, 0.0002)),
              "forearm": osim.Body("forearm", 1.1, osim.Vec3(0.0, -0.12, 0.01), osim.Inertia(0.006, 0.001, 0.0055))}  # fmt: skip

    def joints(ground, b):
        return [osim.UniversalJoint("shoulder", ground, osim.Vec3(0.02, 0.3, -0.01), osim.Vec3(0.2, -0.1, 0.3), b["arm"], osim.Vec3(0.0, 0.01, 0.002), osim.Vec3(0.05, 0.1, -0.05)),
                osim.PinJoint("elbow", b["arm"], osim.Vec3(0.005, -0.29, 0.01), osim.Vec3(0.0, 0.1, 0.0), b["forearm"], osim.Vec3(0.0, 0.0, 0.0), osim.Vec3(0.0, 0.0, 0.0))]  # fmt: skip

    ranges = {"shoulder_coord_0": (-1.0, 1.2), "shoulder_coord_1": (-0.8, 0.9), "elbow_coord_0": (0.0, 2.2)}
    paths = {
        "flexor": [("ground", (0.05, 0.32, 0.03)), ("arm", (0.03, -0.1, 0.02)), ("arm", (0.035, -0.25, 0.015)), ("forearm", (0.02, -0.05, 0.01))],
        "extensor": [("ground", (-0.04, 0.31, -0.02)), ("arm", (-0.025, -0.15, -0.01)), ("forearm", (-0.02, 0.02, 0.0))],
        "abductor": [("ground", (0.0, 0.35, 0.06)), ("arm", (0.01, -0.05, 0.035))],
    }
    return _model("universal", bodies, joints, ranges, paths, (300.0, 0.12, 0.15, 0.05))


def build_joints():
    bodies = {"trunk": osim.Body("trunk", 2.5, osim.Vec3(0.01, -0.1, 0.02), osim.Inertia(0.02, 0.004, 0.018, 0.001, -0.0005, 0.0002)),
              "carriage": osim.Body("carriage", 0.8, osim.Vec3(0.03, 0.0, -0.01), osim.Inertia(0.002, 0.003, 0.0025)),
              "tip": osim.Body("tip", 0.3, osim.Vec3(0.0, -0.05, 0.0), osim.Inertia(0.0004, 0.0001, 0.0004))}  # fmt: skip

    def joints(ground, b):
        return [osim.GimbalJoint("root", ground, osim.Vec3(0.0, 0.5, 0.0), osim.Vec3(0.3, 0.2, -0.1), b["trunk"], osim.Vec3(0.01, 0.02, 0.0), osim.Vec3(-0.1, 0.05, 0.2)),
                osim.SliderJoint("slide", b["trunk"], osim.Vec3(0.0, -0.2, 0.01), osim.Vec3(0.1, 0.4, -0.2), b["carriage"], osim.Vec3(0.0, 0.0, 0.0), osim.Vec3(0.0, 0.0, 0.3)),
                osim.PinJoint("tip", b["carriage"], osim.Vec3(0.06, 0.0, 0.0), osim.Vec3(0.0, 0.0, 0.0), b["tip"], osim.Vec3(0.0, 0.0, 0.0), osim.Vec3(0.0, 0.0, 0.0))]  # fmt: skip

    ranges = {"root_coord_0": (-0.6, 0.8), "root_coord_1": (-0.7, 0.5), "root_coord_2": (-0.9, 0.9), "slide_coord_0": (-0.02, 0.04), "tip_coord_0": (0.0, 1.5)}
    paths = {
        "front": [("ground", (0.05, 0.55, 0.04)), ("trunk", (0.04, -0.08, 0.03)), ("carriage", (0.02, 0.01, 0.02)), ("tip", (0.01, -0.03, 0.01))],
        "back": [("ground", (-0.05, 0.52, -0.03)), ("trunk", (-0.03, -0.12, -0.02)), ("tip", (-0.01, -0.04, 0.0))],
        "side": [("ground", (0.0, 0.58, 0.07)), ("trunk", (0.01, -0.02, 0.05)), ("carriage", (0.0, 0.02, 0.03))],
    }
    return _model("joints", bodies, joints, ranges, paths, (200.0, 0.1, 0.12, 0.0))


def build_planar():
    bodies = {"plate": osim.Body("plate", 1.2, osim.Vec3(0.02, -0.01, 0.005), osim.Inertia(0.003, 0.004, 0.006, 0.0002, 0.0, -0.0001)),
              "arm": osim.Body("arm", 0.5, osim.Vec3(0.0, -0.08, 0.0), osim.Inertia(0.001, 0.0002, 0.001))}  # fmt: skip

    def joints(ground, b):
        return [osim.PlanarJoint("planar", ground, osim.Vec3(0.0, 0.2, 0.01), osim.Vec3(0.2, -0.3, 0.1), b["plate"], osim.Vec3(0.01, 0.0, -0.02), osim.Vec3(0.0, 0.1, 0.25)),
                osim.PinJoint("hinge", b["plate"], osim.Vec3(0.05, -0.02, 0.0), osim.Vec3(0.0, 0.0, 0.0), b["arm"], osim.Vec3(0.0, 0.0, 0.0), osim.Vec3(0.0, 0.0, 0.0))]  # fmt: skip

    ranges = {"planar_coord_0": (-0.8, 0.9), "planar_coord_1": (-0.05, 0.06), "planar_coord_2": (-0.04, 0.05), "hinge_coord_0": (0.0, 1.6)}
    paths = {
        "pull": [("ground", (0.06, 0.25, 0.03)), ("plate", (0.03, 0.01, 0.02)), ("arm", (0.01, -0.04, 0.01))],
        "push": [("ground", (-0.05, 0.18, -0.02)), ("plate", (-0.02, -0.02, -0.01)), ("arm", (-0.01, -0.05, 0.0))],
    }
    return _model("planar", bodies, joints, ranges, paths, (150.0, 0.08, 0.1, 0.0))


def main():
    for name, build, seed in (("universal", build_universal, 20261219), ("joints", build_joints, 20261220), ("planar", build_planar, 20261221)):
        path = HERE / f"{name}.osim"
        build().printToXML(str(path))
        (HERE / f"{name}_reference.json").write_text(json.dumps(reference(path, seed)))
        print("wrote", path, f"and {name}_reference.json")


if __name__ == "__main__":
    main()
