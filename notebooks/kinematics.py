# %% [markdown]
# # Markers to joint angles: the thesis method and optimal inverse kinematics
#
# Model 1 of the thesis (§2.2.1 B-D). Markers of the Fig 2.7 set are synthesised from a known
# whole-hand grasp; the thesis' surface-to-skeleton mapping (Algorithm 2.2) and the optimal
# marker least squares recover the joint angles, with and without marker noise and through
# an occlusion. Then the thesis' model comparisons (§2.3.1 B-C): palm arc and thumb DoFs.

# %%
import numpy as np

from hand_ocp import Hand, io
from hand_ocp.reports import motions
from hand_ocp import kinematics as sk

hand = Hand.default()
model = hand.pinocchio_model
t = np.arange(100) / 100.0
q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
markers = hand.synthesize_markers(q, rate=100.0)
print(len(markers.names), "markers:", " ".join(markers.names))

# %% [markdown]
# Noise-free: the thesis method is exact up to round-off (its assumptions hold for the
# synthetic markers), the optimal method up to IPOPT's tolerance.

# %%
thesis = hand.markers_to_angles(markers, method="thesis")
optimal = hand.markers_to_angles(markers, method="optimal")
for res in (thesis, optimal):
    print(f"{res.method:8s} max |q - q_true| = {np.abs(res.q - q).max():.1e} rad, max E_i = {np.nanmax(res.marker_error) * 1e3:.1e} mm, "
          f"{res.timing['solve'] * 1e3:.0f} ms")
assert np.abs(thesis.q - q).max() < 1e-10 and np.abs(optimal.q - q).max() < 1e-5

# %% [markdown]
# The thesis method's by-products: centres of rotation beneath the markers (Fig 2.10) and the
# surface angles Q, linearly related to the skeletal ones (Figs 2.15-2.16).

# %%
k = 60
pip = markers.names.index("PIP2")
print("PIP2 marker  [mm]:", np.round(1e3 * markers.positions[k, pip], 2))
print("PIP2 centre  [mm]:", np.round(1e3 * thesis.centres_of_rotation["PIP2"][k], 2))
j = hand.joint_names.index("index_pip_flex")
slope, intercept = np.polyfit(np.degrees(thesis.surface_q[:, j]), np.degrees(thesis.q[:, j]), 1)
print(f"index PIP: q = {slope:.3f} Q {intercept:+.2f}°")

# %% [markdown]
# With 0.5 mm marker noise: the optimal method uses every marker at once (and refines the
# hand base frame from all base-fixed markers), the thesis method each triangle on its own.

# %%
noisy = hand.synthesize_markers(q, rate=100.0, noise=0.0005, seed=1)
for label, res in (("thesis", hand.markers_to_angles(noisy, method="thesis")),
                   ("optimal, per frame", hand.markers_to_angles(noisy, mode="frame")),
                   ("optimal, trajectory", hand.markers_to_angles(noisy, smoothness=1e-5))):  # fmt: skip
    print(f"{label:20s} joint-angle RMS error {np.degrees(np.sqrt(np.mean((res.q - q) ** 2))):.2f}°, "
          f"RMS E_i {1e3 * np.sqrt(np.nanmean(res.marker_error ** 2)):.2f} mm")

# %% [markdown]
# An occluded marker through a C3D file: the thesis method reports the gap, the optimal
# method bridges it. Tip2 is the only marker on the distal phalanx, so inside the gap the DIP
# angle is carried by the smoothness term alone (it interpolates linearly in time): for this
# fast grasp the reconstructed Tip2 is then off by about 2 mm. An occluded DIP2 marker, by
# contrast, is bridged exactly, because PIP2 and Tip2 still fix both PIP and DIP angles.

# %%
occluded = hand.synthesize_markers(q, rate=100.0, occlusions={"Tip2": (40, 60)})
path = io.write_c3d("occluded.c3d", occluded.names, occluded.positions, occluded.rate)
names, X, rate, start = io.read_markers(path)
trial = sk.MarkerData(names, X, rate, start)
gap = hand.markers_to_angles(trial, method="thesis")
print("thesis gaps:", gap.gaps, "| frames without index angles:", int(np.isnan(gap.q).any(axis=1).sum()))
bridged = hand.markers_to_angles(trial)
i = names.index("Tip2")
truth = hand.synthesize_markers(q).positions[40:60, i]
print(f"optimal: Tip2 reconstructed within {1e3 * np.linalg.norm(bridged.reconstructed[40:60, i] - truth, axis=1).max():.3f} mm in the gap")

# %% [markdown]
# §2.3.1 B-C on a synthetic thumb-little finger opposition: a rigid palm cannot place the
# little finger, the 4- and 5-DoF thumbs cannot place the thumb (cf. Figs 2.11-2.13).

# %%
opposition = hand.synthesize_markers(motions.opposition(hand.joint_names, np.linspace(0, 1, 21)))
palm = sk.compare_models(hand, opposition, sk.PALM_MODELS)
thumb = sk.compare_models(hand, opposition, sk.THUMB_MODELS)
print(sk.comparison_table(palm, ["MCP4", "Tip4", "MCP5", "Tip5"]))
print(sk.comparison_table(thumb, ["CMC1", "MCP1", "IP1", "Tip1"]))
