# %% [markdown]
# # Exact moment arms vs finite differences
#
# hand_ocp builds every musculotendon length `l_mt(q)` as a CasADi expression on top of
# Pinocchio's forward kinematics, with Garner-Pandy cylinder wrapping written with
# `casadi.if_else`. The moment arms `J = -dl_mt/dq` (thesis Eq 3.13) are then exact
# automatic derivatives. The thesis used forward differences (Eq 3.15, delta = 1e-5 rad).

# %%
import numpy as np

from hand_ocp import Hand

hand = Hand.default()
print(hand.n_paths, "paths:", ", ".join(hand.path_names[:8]), "...")

# %% [markdown]
# Moment arms of the index finger tendons about the index MCP flexion at neutral, in mm.

# %%
q = np.zeros(hand.nq)
J = hand.moment_arms(q)
j = hand.joint_names.index("index_mcp_flex")
for name in ("FDS2", "FDP2", "EDC2", "EIP", "LU1", "DI1-I", "PI1"):
    print(f"{name:6s} {J[hand.path_names.index(name), j] * 1e3:+7.2f} mm")

# %% [markdown]
# AD against forward (the thesis) and central differences at a random posture: forward
# differences carry an O(delta) bias, central differences O(delta²), AD none.

# %%
rng = np.random.default_rng(0)
lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
q = rng.uniform(lo, hi)
J = hand.moment_arms(q)
for delta in (1e-3, 1e-5, 1e-7):
    fwd = np.abs(hand.moment_arms_fd(q, delta, "forward") - J).max()
    cen = np.abs(hand.moment_arms_fd(q, delta, "central") - J).max()
    print(f"delta = {delta:.0e} rad: max |FD - AD| forward {fwd:.1e} m, central {cen:.1e} m")

# %% [markdown]
# Next to a wrap onset a forward step can cross the onset; AD stays exact. Here the EDC2
# tendon starts wrapping its MCP cylinder as the index MCP flexes.

# %%
w = hand.wrapping_fun()
k = hand.obstacle_names.index([n for n in hand.obstacle_names if n.startswith("EDC2:")][0])
angles = np.radians(np.linspace(40, 75, 351))
flags = [float(w(np.where(np.arange(hand.nq) == j, a, 0.0))[k]) for a in angles]
onset = angles[int(np.argmax(flags))]
print(f"EDC2 wraps its MCP cylinder from {np.degrees(onset):.1f} deg of MCP flexion")
q = np.zeros(hand.nq)
q[j] = onset
print("moment arm there:", f"{hand.moment_arms(q)[hand.path_names.index('EDC2'), j] * 1e3:+.3f} mm")
