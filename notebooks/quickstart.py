# %% [markdown]
# # hand_ocp quickstart: the skeleton and its dynamics
#
# The default hand is the thesis' 26-DoF model (Table 2.4 chains, Table 2.5 anthropometry)
# as a URDF loaded into Pinocchio. Its dynamics are Pinocchio's algorithms evaluated on
# `casadi.SX`, so every quantity is also a symbolic `casadi.Function`.

# %%
import casadi as ca
import numpy as np
import pinocchio as pin

from hand_ocp import Hand
from hand_ocp.reports import markdown, scenarios

hand = Hand.default()
print(hand)
print(markdown.format_dof_table(hand))

# %% [markdown]
# Link torque of a flexed index finger at rest (gravity along -z of {BH}: palm down),
# checked against numeric `pin.rnea`, and the torque the muscles must supply once the
# passive tissues (Eqs 2.31-2.33) are accounted for.

# %%
q = np.zeros(hand.nq)
for name, deg in {"index_mcp_flex": 45, "index_pip_flex": 60, "index_dip_flex": 30}.items():
    q[hand.joint_names.index(name)] = np.radians(deg)
zero = np.zeros(hand.nq)
tau_link = hand.inverse_dynamics(q, zero, zero)
tau_numeric = pin.rnea(hand.pinocchio_model, hand.pinocchio_model.createData(), q, zero, zero)
print("max |symbolic - pin.rnea| =", np.abs(tau_link - tau_numeric).max(), "N·m")
j = hand.joint_names.index("index_mcp_flex")
print(f"index MCP: link {tau_link[j]:+.4f} N·m, passive {hand.passive_torque(q, zero)[j]:+.4f} N·m, "
      f"muscles must supply {hand.joint_torque(q, zero, zero)[j]:+.4f} N·m")

# %% [markdown]
# Exact derivatives come for free: the Jacobian of the joint torque with respect to q
# through CasADi's automatic differentiation.

# %%
f = hand.joint_torque_fun()
qs, vs, as_ = ca.SX.sym("q", hand.nq), ca.SX.sym("v", hand.nq), ca.SX.sym("a", hand.nq)
dtau_dq = ca.Function("dtau_dq", [qs, vs, as_], [ca.jacobian(f(qs, vs, as_), qs)])
print("d tau / d q at the index MCP row:", np.round(np.asarray(dtau_dq(q, zero, zero))[j, 7:10], 5), "N·m/rad")

# %% [markdown]
# The thesis' Eq 2.34 motion and the figures of §2.3.2.

# %%
report = scenarios.skeletal_dynamics_report(hand)
print(markdown.format_report(report, hand))
