"""Symbolic RNEA/CRBA/gravity/kinematics against Pinocchio's numeric algorithms."""

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_states


def _rel(x, ref):
    return np.abs(x - ref).max() / max(np.abs(ref).max(), 1e-300)


@pytest.mark.parametrize("model_name", ["hand", "upper_limb"])
def test_rnea_crba_gravity_match_pinocchio(model_name, request):
    hand = request.getfixturevalue(model_name)
    model = hand.pinocchio_model
    data = model.createData()
    q, v, a = random_states(hand, 20, seed=1)
    tau = hand.inverse_dynamics(q, v, a)
    for k in range(20):
        ref_tau = pin.rnea(model, data, q[k], v[k], a[k])
        assert _rel(tau[k], ref_tau) < 1e-10, f"RNEA differs from pin.rnea at state {k}"
        M = hand.mass_matrix(q[k])
        ref_M = pin.crba(model, data, q[k])
        ref_M = np.triu(ref_M) + np.triu(ref_M, 1).T
        assert _rel(M, ref_M) < 1e-10, f"CRBA differs at state {k}"
        ref_g = pin.computeGeneralizedGravity(model, data, q[k])
        assert _rel(hand.gravity(q[k]), ref_g) < 1e-10, f"gravity differs at state {k}"


@pytest.mark.parametrize("model_name", ["hand", "upper_limb"])
def test_ad_jacobian_matches_rnea_derivatives(model_name, request):
    import casadi as ca

    hand = request.getfixturevalue(model_name)
    model = hand.pinocchio_model
    data = model.createData()
    f = hand.inverse_dynamics_fun()
    qs, vs, as_ = ca.SX.sym("q", hand.nq), ca.SX.sym("v", hand.nq), ca.SX.sym("a", hand.nq)
    tau = f(qs, vs, as_)
    jac = ca.Function("rnea_jacobians", [qs, vs, as_], [ca.jacobian(tau, qs), ca.jacobian(tau, vs), ca.jacobian(tau, as_)])
    q, v, a = random_states(hand, 5, seed=2)
    for k in range(5):
        dq, dv, da = (np.asarray(x.full()) for x in jac(q[k], v[k], a[k]))
        ref_dq, ref_dv, ref_da = pin.computeRNEADerivatives(model, data, q[k], v[k], a[k])
        ref_da = np.triu(ref_da) + np.triu(ref_da, 1).T
        assert np.abs(dq - ref_dq).max() < 1e-8 * max(1.0, np.abs(ref_dq).max()), "d tau / d q"
        assert np.abs(dv - ref_dv).max() < 1e-8 * max(1.0, np.abs(ref_dv).max()), "d tau / d v"
        assert np.abs(da - ref_da).max() < 1e-8 * max(1.0, np.abs(ref_da).max()), "d tau / d a = M"


def test_body_placements_match_frame_placements(hand):
    model = hand.pinocchio_model
    data = model.createData()
    q, _, _ = random_states(hand, 3, seed=3)
    for k in range(3):
        placements = hand.body_placements(q[k])
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        assert set(placements) == {f.name for f in model.frames if f.type == pin.FrameType.BODY}
        for name, T in placements.items():
            ref = data.oMf[model.getFrameId(name)]
            assert np.abs(T[:3, 3] - ref.translation).max() < 1e-12, f"{name} position (m)"
            assert np.abs(T[:3, :3] - ref.rotation).max() < 1e-12, f"{name} rotation"


def test_compiled_c_equals_casadi_vm(hand):
    q, v, a = random_states(hand, 4, seed=4)
    vm = hand.inverse_dynamics_fun()
    c = hand.inverse_dynamics_fun(compiled=True)
    for k in range(4):
        assert np.abs(np.asarray(c(q[k], v[k], a[k])) - np.asarray(vm(q[k], v[k], a[k]))).max() < 1e-12  # N·m


def test_batch_equals_single(hand):
    q, v, a = random_states(hand, 6, seed=5)
    batch = hand.joint_torque(q, v, a)
    assert batch.shape == (6, hand.nq)
    for k in range(6):
        assert np.abs(batch[k] - hand.joint_torque(q[k], v[k], a[k])).max() < 1e-14


def test_backend_choice_follows_the_environment(monkeypatch):
    """HAND_OCP_BACKEND forces a backend; an unknown or unavailable one is refused; unset, the
    choice follows whether pinocchio.casadi imports."""
    from hand_ocp import symbolic

    monkeypatch.setenv("HAND_OCP_BACKEND", "bridge")
    assert symbolic.backend_name() == "compiled bridge"
    monkeypatch.setenv("HAND_OCP_BACKEND", "cppad")
    with pytest.raises(symbolic.BackendError, match="must be 'bridge' or 'pinocchio.casadi'"):
        symbolic.backend_name()
    monkeypatch.setattr(symbolic, "_pinocchio_casadi", lambda: None)
    monkeypatch.setenv("HAND_OCP_BACKEND", "pinocchio.casadi")
    with pytest.raises(symbolic.BackendError, match="not importable"):
        symbolic.backend_name()
    monkeypatch.delenv("HAND_OCP_BACKEND")
    assert symbolic.backend_name() == "compiled bridge"
    monkeypatch.setattr(symbolic, "_pinocchio_casadi", lambda: object())
    assert symbolic.backend_name() == "pinocchio.casadi"
