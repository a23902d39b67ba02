"""Make ``dependent.osim`` and OpenSim 4.6's numbers for it (``dependent_reference.json``).

Run with OpenSim's Python package in its own environment (see
``make_single_wraps_reference.py``)::

    /tmp/osim/bin/python tests/data/osim/make_dependent.py

A finger whose joint angles are functions of its coordinates:

* ``mcp`` (``CustomJoint``): flexion a ``SimmSpline`` of ``mcp_flex``; abduction
  ``LinearFunction(0.8, 0.05)`` of ``mcp_abd``; a twist ``PolynomialFunction`` (0.1 x^2 + 0.2 x)
  of ``mcp_flex``; a translation ``MultiplierFunction`` (0.002 x a ``SimmSpline``) of
  ``mcp_flex``;
* ``pip``, ``dip`` (``CustomJoint``s), with ``dip_flex`` coupled to ``pip_flex`` by a
  ``CoordinateCouplerConstraint`` through a ``SimmSpline``.

OpenSim's own functions give the dependent coordinate (``Function.calcValue`` and its
derivatives), so the reference is OpenSim's throughout: lengths and ``-dl/dq`` (the total
derivative, the coupled coordinate moved with its independent one) at 200 seeded postures,
and inverse dynamics of every mobility at 5 seeded states (3 at rest, 2 moving) with
consistent dependent speeds and accelerations.
"""

import json
from pathlib import Path

import numpy as np
import opensim as osim

HERE = Path(__file__).parent
H = 1e-6


def _axis(name, coordinate, axis, function):
    return f"<TransformAxis name=\"{name}\"><coordinates>{coordinate}</coordinates><axis>{axis}</axis>{function}</TransformAxis>"


ZERO = '<Constant name="function"><value>0</value></Constant>'
SPLINE = '<SimmSpline name="{n}"><x>{x}</x><y>{y}</y></SimmSpline>'


def _joint(name, parent, child, coords, axes, offset):
    cs = "".join(f"<Coordinate name=\"{c}\"><default_value>0</default_value><range>{lo} {hi}</range></Coordinate>" for c, lo, hi in coords)
    return f"""<CustomJoint name="{name}"><socket_parent_frame>{parent}_off</socket_parent_frame><socket_child_frame>{child}_off</socket_child_frame>
<coordinates>{cs}</coordinates><frames>
<PhysicalOffsetFrame name="{parent}_off"><socket_parent>/{'ground' if parent == 'ground' else 'bodyset/' + parent}</socket_parent><translation>{offset}</translation><orientation>0.05 -0.1 0.2</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="{child}_off"><socket_parent>/bodyset/{child}</socket_parent><translation>-0.001 0.0005 0</translation><orientation>0 0.05 0</orientation></PhysicalOffsetFrame>
</frames><SpatialTransform>{''.join(axes)}</SpatialTransform></CustomJoint>"""


def model_text():
    mcp_axes = [
        _axis("rotation1", "mcp_flex", "0.1 0.05 0.99", SPLINE.format(n="function", x="-0.5 0 0.5 1 1.6", y="-0.45 0.02 0.55 1 1.5")),
        _axis("rotation2", "mcp_abd", "0.05 1 0.1", '<LinearFunction name="function"><coefficients>0.8 0.05</coefficients></LinearFunction>'),
        _axis("rotation3", "mcp_flex", "1 0 0", '<PolynomialFunction name="function"><coefficients>0.1 0.2 0</coefficients></PolynomialFunction>'),
        _axis("translation1", "mcp_flex", "1 0 0", '<MultiplierFunction name="function"><function>' + SPLINE.format(n="f", x="-0.5 0.3 1.6", y="0 0.4 1") + "</function><scale>0.002</scale></MultiplierFunction>"),
        _axis("translation2", "", "0 1 0", ZERO), _axis("translation3", "", "0 0 1", ZERO),
    ]
    hinge = lambda c: [_axis("rotation1", c, "0 0 1", '<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction>'),  # noqa: E731
                       _axis("rotation2", "", "0 1 0", ZERO), _axis("rotation3", "", "1 0 0", ZERO),
                       _axis("translation1", "", "1 0 0", ZERO), _axis("translation2", "", "0 1 0", ZERO), _axis("translation3", "", "0 0 1", ZERO)]
    joints = [_joint("mcp", "ground", "proximal", [("mcp_flex", -0.5, 1.6), ("mcp_abd", -0.4, 0.4)], mcp_axes, "0.07 0.01 0.005"),
              _joint("pip", "proximal", "middle", [("pip_flex", 0, 1.8)], hinge("pip_flex"), "0.045 0 0"),
              _joint("dip", "middle", "distal", [("dip_flex", 0, 1.3)], hinge("dip_flex"), "0.028 0 0")]
    bodies = "".join(f'<Body name="{n}"><mass>{m}</mass><mass_center>{c}</mass_center><inertia>{i}</inertia></Body>'
                     for n, m, c, i in (("proximal", 0.03, "0.02 0.001 0", "2e-6 5e-6 5e-6 0 0 0"), ("middle", 0.02, "0.012 0 0.001", "1e-6 3e-6 3e-6 0 0 0"),
                                        ("distal", 0.01, "0.008 0 0", "5e-7 1e-6 1e-6 0 0 0")))  # fmt: skip
    paths = {"flexor": [("ground", "0 -0.008 0"), ("proximal", "0.01 -0.009 0"), ("proximal", "0.04 -0.008 0"), ("middle", "0.01 -0.007 0"), ("distal", "0.005 -0.005 0")],
             "extensor": [("ground", "0 0.009 0"), ("proximal", "0.02 0.008 0.001"), ("middle", "0.005 0.006 0"), ("distal", "0.004 0.004 0")],
             "interosseus": [("ground", "0.05 -0.002 0.012"), ("proximal", "0.015 -0.001 0.009"), ("middle", "0.008 0.004 0.004")]}
    muscles = ""
    for name, pts in paths.items():
        pp = "".join(f'<PathPoint name="{name}-P{k}"><socket_parent_frame>/{"ground" if b == "ground" else "bodyset/" + b}</socket_parent_frame><location>{loc}</location></PathPoint>'
                     for k, (b, loc) in enumerate(pts))  # fmt: skip
        muscles += (f'<Thelen2003Muscle name="{name}"><GeometryPath name="path"><PathPointSet><objects>{pp}</objects></PathPointSet></GeometryPath>'
                    "<max_isometric_force>80</max_isometric_force><optimal_fiber_length>0.05</optimal_fiber_length><tendon_slack_length>0.06</tendon_slack_length></Thelen2003Muscle>")
    coupler = ('<CoordinateCouplerConstraint name="dip_coupler"><coupled_coordinates_function>' + SPLINE.format(n="f", x="0 0.5 1 1.8", y="0 0.3 0.7 1.2")
               + "</coupled_coordinates_function><independent_coordinate_names>pip_flex</independent_coordinate_names><dependent_coordinate_name>dip_flex</dependent_coordinate_name>"
               "<scale_factor>1</scale_factor></CoordinateCouplerConstraint>")
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="dependent"><gravity>0 -9.80665 0</gravity>
<BodySet name="bodyset"><objects>{bodies}</objects></BodySet><JointSet name="jointset"><objects>{''.join(joints)}</objects></JointSet>
<ConstraintSet name="constraintset"><objects>{coupler}</objects></ConstraintSet><ForceSet name="forceset"><objects>{muscles}</objects></ForceSet>
</Model></OpenSimDocument>
"""


def main():
    path = HERE / "dependent.osim"
    path.write_text(model_text())
    model = osim.Model(str(path))
    state = model.initSystem()
    cs = model.getCoordinateSet()
    coord = {cs.get(i).getName(): cs.get(i) for i in range(cs.getSize())}
    independent = ["mcp_flex", "mcp_abd", "pip_flex"]
    fn = osim.CoordinateCouplerConstraint.safeDownCast(model.getConstraintSet().get("dip_coupler")).getFunction()
    f = lambda x: fn.calcValue(osim.Vector(1, float(x)))  # noqa: E731
    df = lambda x, order: fn.calcDerivative(osim.StdVectorInt([0] * order), osim.Vector(1, float(x)))  # noqa: E731
    muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]

    def lengths(q):
        for name, x in zip(independent, q):
            coord[name].setValue(state, float(x), False)
        coord["dip_flex"].setValue(state, f(q[2]), False)
        model.realizePosition(state)
        return np.array([m.getLength(state) for m in muscles])

    rng = np.random.default_rng(20261218)
    lo = np.array([coord[c].getRangeMin() for c in independent])
    hi = np.array([coord[c].getRangeMax() for c in independent])
    Q = rng.uniform(lo, hi, size=(200, 3))
    L = [lengths(q).tolist() for q in Q]
    FD = [np.array([-(lengths(q + H * e) - lengths(q - H * e)) / (2 * H) for e in np.eye(3)]).T.tolist() for q in Q]
    for m in muscles:
        m.setAppliesForce(state, False)
    solver = osim.InverseDynamicsSolver(model)
    order = ["mcp_flex", "mcp_abd", "pip_flex", "dip_flex"]  # the mobilities, in tree order
    ID = {"q_rad": [], "u_rad_s": [], "udot_rad_s2": [], "tau_all": [], "dependent": []}
    for k in range(5):  # states 0-2 at rest (gravity and M udot), 3-4 moving (velocity terms too)
        q, u, ud = rng.uniform(lo, hi), rng.normal(0, 2, 3) * (k >= 3), rng.normal(0, 10, 3)
        qd, uD = f(q[2]), df(q[2], 1) * u[2]
        udD = df(q[2], 2) * u[2] ** 2 + df(q[2], 1) * ud[2]
        for name, x, v in zip(order, [*q, qd], [*u, uD]):
            coord[name].setValue(state, float(x), False)
            coord[name].setSpeedValue(state, float(v))
        model.realizeVelocity(state)
        tau = solver.solve(state, osim.Vector([*ud, udD]))
        ID["q_rad"].append(q.tolist())
        ID["u_rad_s"].append(u.tolist())
        ID["udot_rad_s2"].append(ud.tolist())
        ID["tau_all"].append([tau.get(k) for k in range(4)])
        ID["dependent"].append([qd, df(q[2], 1)])
    out = {"source": f"OpenSim {osim.__version__}, {path.name}", "coordinates": independent, "mobilities": order, "muscles": [m.getName() for m in muscles],
           "q_rad": Q.tolist(), "lengths_m": L, "fd_minus_dl_dq_m": FD, "fd_step": H, "inverse_dynamics": ID}
    (HERE / "dependent_reference.json").write_text(json.dumps(out))
    print("wrote", path, "and dependent_reference.json")


if __name__ == "__main__":
    main()
