"""Make ``custom_joints.osim`` with OpenSim's API and OpenSim 4.6's numbers for it
(``custom_joints_reference.json``).

Run with OpenSim's Python package in its own environment (see
``make_single_wraps_reference.py``)::

    /tmp/osim/bin/python tests/data/osim/make_custom_joints.py

A finger-like chain written by OpenSim itself (``Model.printToXML``):

* ``mcp`` (``CustomJoint``, ground to ``proximal``): two constant translations, flexion
  ``mcp_flex`` about a tilted axis, abduction ``mcp_abd`` with an intercept
  (``LinearFunction(1, 0.05)``), a constant twist; offset parent and child frames;
* ``pip`` (``PinJoint``, ``proximal`` to ``middle``), offset frames;
* ``dip`` (``PinJoint``, ``middle`` to ``distal``), its coordinate locked at 0.3 rad;
* three muscles over the chain, via points on every body; the flexor has a
  ``ConditionalPathPoint`` on the proximal phalanx, on the path for PIP flexion in [0.8, 1.8] rad;
* a marker on ground and one on each body (whose link frames are the offset child frames).

The reference: lengths, ``-dl/dq`` (central differences, h = 1e-6) and the markers' ground
locations at 200 seeded postures, and inverse dynamics (gravity on, muscles off) at 5 seeded
states.
"""

import json
from pathlib import Path

import numpy as np
import opensim as osim

HERE = Path(__file__).parent
H = 1e-6


def _axis(st, index, axis, coordinate=None, function=None):
    ta = st.updTransformAxis(index)
    ta.setAxis(osim.Vec3(*axis))
    if coordinate is not None:
        ta.setCoordinateNames(osim.ArrayStr(coordinate, 1))
    ta.set_function(function)


def build():
    m = osim.Model()
    m.setName("custom_joints")
    m.setGravity(osim.Vec3(0, -9.80665, 0))
    bodies = {}
    for name, mass, com, inertia in (("proximal", 0.03, (0.02, 0.001, 0.0), (2e-6, 5e-6, 5e-6)),
                                     ("middle", 0.02, (0.012, 0.0, 0.001), (1e-6, 3e-6, 3e-6)),
                                     ("distal", 0.01, (0.008, 0.0, 0.0), (5e-7, 1e-6, 1e-6))):
        bodies[name] = osim.Body(name, mass, osim.Vec3(*com), osim.Inertia(*inertia))
        m.addBody(bodies[name])
    st = osim.SpatialTransform()
    _axis(st, 0, (0.1, 0.05, 0.99), "mcp_flex", osim.LinearFunction(1, 0))
    _axis(st, 1, (0.05, 1.0, 0.1), "mcp_abd", osim.LinearFunction(1, 0.05))
    _axis(st, 2, (1, 0, 0), None, osim.Constant(0.1))
    _axis(st, 3, (1, 0, 0), None, osim.Constant(0.003))
    _axis(st, 4, (0, 1, 0), None, osim.Constant(0.004))
    _axis(st, 5, (0, 0, 1), None, osim.Constant(0))
    mcp = osim.CustomJoint("mcp", m.getGround(), osim.Vec3(0.07, 0.01, 0.005), osim.Vec3(0.1, -0.2, 0.3),
                           bodies["proximal"], osim.Vec3(-0.002, 0.001, 0.0), osim.Vec3(0.05, 0.1, -0.1), st)
    pip = osim.PinJoint("pip", bodies["proximal"], osim.Vec3(0.045, 0.0, 0.0), osim.Vec3(0, 0, 0.05),
                        bodies["middle"], osim.Vec3(0.0, 0.001, 0.0), osim.Vec3(0, 0.02, 0))
    dip = osim.PinJoint("dip", bodies["middle"], osim.Vec3(0.028, 0.0, 0.0), osim.Vec3(0, 0, 0),
                        bodies["distal"], osim.Vec3(0, 0, 0), osim.Vec3(0, 0, 0))
    for j in (mcp, pip, dip):
        m.addJoint(j)
    ranges = {"mcp_flex": (-0.3, 1.5), "mcp_abd": (-0.4, 0.4), "pip_coord_0": (0.0, 1.8), "dip_coord_0": (0.0, 1.2)}
    for name, (lo, hi) in ranges.items():
        c = m.updCoordinateSet().get(name)
        c.setRangeMin(lo)
        c.setRangeMax(hi)
    dipc = m.updCoordinateSet().get("dip_coord_0")
    dipc.setDefaultValue(0.3)
    dipc.setDefaultLocked(True)
    paths = {
        "flexor": [("ground", (0.0, -0.008, 0.0)), ("proximal", (0.01, -0.009, 0.0)), ("proximal", (0.04, -0.008, 0.0)), ("middle", (0.01, -0.007, 0.0)), ("distal", (0.005, -0.005, 0.0))],
        "extensor": [("ground", (0.0, 0.009, 0.0)), ("proximal", (0.02, 0.008, 0.001)), ("middle", (0.005, 0.006, 0.0)), ("distal", (0.004, 0.004, 0.0))],
        "interosseus": [("ground", (0.05, -0.002, 0.012)), ("proximal", (0.015, -0.001, 0.009)), ("middle", (0.008, 0.004, 0.004))],
    }
    for name, points in paths.items():
        mus = osim.Thelen2003Muscle(name, 80.0, 0.05, 0.06, 0.1)
        for k, (body, loc) in enumerate(points):
            frame = m.getGround() if body == "ground" else bodies[body]
            mus.addNewPathPoint(f"{name}-P{k + 1}", frame, osim.Vec3(*loc))
        m.addForce(mus)
    for name, body, loc in (("knuckle", "ground", (0.07, 0.02, 0.0)), ("proximal_dorsum", "proximal", (0.02, 0.01, 0.002)),
                            ("middle_dorsum", "middle", (0.012, 0.008, -0.001)), ("nail", "distal", (0.01, 0.005, 0.0))):
        m.addMarker(osim.Marker(name, m.getGround() if body == "ground" else bodies[body], osim.Vec3(*loc)))
    m.finalizeConnections()
    return m


PULLEY = """<ConditionalPathPoint name="flexor-pulley"><socket_parent_frame>/bodyset/proximal</socket_parent_frame>
<location>0.03 -0.004 0</location><socket_coordinate>/jointset/pip/pip_coord_0</socket_coordinate><range>0.8 1.8</range></ConditionalPathPoint>"""


MOVING = """<MovingPathPoint name="extensor-moving"><socket_parent_frame>/bodyset/middle</socket_parent_frame>
<socket_x_coordinate>/jointset/pip/pip_coord_0</socket_x_coordinate><socket_y_coordinate>/jointset/pip/pip_coord_0</socket_y_coordinate>
<socket_z_coordinate>/jointset/pip/pip_coord_0</socket_z_coordinate>
<x_location><SimmSpline name="x_location"><x>0 0.6 1.2 1.8</x><y>0.002 0.004 0.0045 0.003</y></SimmSpline></x_location>
<y_location><LinearFunction name="y_location"><coefficients>0.001 0.006</coefficients></LinearFunction></y_location>
<z_location><Constant name="z_location"><value>0.0005</value></Constant></z_location></MovingPathPoint>"""


def add_pulley(path):
    """The flexor's ConditionalPathPoint, written into the file (building it through the Python
    API crashes OpenSim 4.6); OpenSim then reads it back like any model file."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(path)
    muscle = next(f for f in tree.getroot().iter("Thelen2003Muscle") if f.get("name") == "flexor")
    muscle.find("GeometryPath/PathPointSet/objects").insert(3, ET.fromstring(PULLEY))
    extensor = next(f for f in tree.getroot().iter("Thelen2003Muscle") if f.get("name") == "extensor")
    extensor.find("GeometryPath/PathPointSet/objects").insert(2, ET.fromstring(MOVING))
    tree.write(path, xml_declaration=True, encoding="UTF-8")


def reference(path, seed, n=200):
    """OpenSim's numbers for the model file at ``path``: lengths and ``-dl/dq`` (central
    differences, h = H) at ``n`` seeded postures, inverse dynamics (gravity on, muscles off) at
    5 seeded states, the unlocked coordinates and the muscles, in the reference JSON's layout."""
    model = osim.Model(str(path))
    state = model.initSystem()
    cs = model.getCoordinateSet()
    coords = [cs.get(i) for i in range(cs.getSize()) if not cs.get(i).getLocked(state)]
    muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
    rng = np.random.default_rng(seed)
    lo = np.array([c.getRangeMin() for c in coords])
    hi = np.array([c.getRangeMax() for c in coords])

    def lengths(q):
        for c, x in zip(coords, q):
            c.setValue(state, float(x), False)
        model.realizePosition(state)
        return np.array([mu.getLength(state) for mu in muscles])

    Q = rng.uniform(lo, hi, size=(n, len(coords)))
    L = [lengths(q).tolist() for q in Q]
    ms = model.getMarkerSet()
    markers = [ms.get(i) for i in range(ms.getSize())]
    M = []
    for q in Q:
        lengths(q)
        M.append([mk.getLocationInGround(state).to_numpy().tolist() for mk in markers])
    FD = []
    for q in Q:
        cols = [-(lengths(q + H * e) - lengths(q - H * e)) / (2 * H) for e in np.eye(len(coords))]
        FD.append(np.array(cols).T.tolist())
    for mu in muscles:  # inverse dynamics of the skeleton: gravity on, muscles off
        mu.setAppliesForce(state, False)
    solver = osim.InverseDynamicsSolver(model)
    ID = {"q_rad": [], "u_rad_s": [], "udot_rad_s2": [], "tau": []}
    for _ in range(5):
        q, u, ud = rng.uniform(lo, hi), rng.normal(0, 2, len(coords)), rng.normal(0, 10, len(coords))
        for c, x, v in zip(coords, q, u):
            c.setValue(state, float(x), False)
            c.setSpeedValue(state, float(v))
        model.realizeVelocity(state)
        udot = osim.Vector(state.getNU(), 0.0)
        for c, a in zip(coords, ud):
            udot.set(_u_index(model, state, c), float(a))
        tau = solver.solve(state, udot)
        ID["q_rad"].append(q.tolist())
        ID["u_rad_s"].append(u.tolist())
        ID["udot_rad_s2"].append(ud.tolist())
        ID["tau"].append([tau.get(_u_index(model, state, c)) for c in coords])
    return {"source": f"OpenSim {osim.__version__}, {Path(path).name}", "coordinates": [c.getName() for c in coords], "muscles": [mu.getName() for mu in muscles],
            "q_rad": Q.tolist(), "lengths_m": L, "fd_minus_dl_dq_m": FD, "fd_step": H, "inverse_dynamics": ID,
            "markers": [mk.getName() for mk in markers], "markers_m": M}


def main():
    path = HERE / "custom_joints.osim"
    build().printToXML(str(path))
    add_pulley(path)
    (HERE / "custom_joints_reference.json").write_text(json.dumps(reference(path, 20261217)))
    print("wrote", path, "and custom_joints_reference.json")


def _u_index(model, state, coordinate):
    """Index of the coordinate's speed in the state's u: the coordinates of the joints before
    its own (a chain: mobilized bodies in joint order, q = u), plus its place in its joint."""
    joints = [model.getJointSet().get(i) for i in range(model.getJointSet().getSize())]
    before = 0
    for j in joints:
        names = [j.get_coordinates(k).getName() for k in range(j.numCoordinates())]
        if coordinate.getName() in names:
            return before + names.index(coordinate.getName())
        before += len(names)
    raise KeyError(coordinate.getName())


if __name__ == "__main__":
    main()
