"""Model 1, the thesis' surface-to-skeleton method (Algorithm 2.2, Eqs 2.8-2.28, Appendix A).

Surface inverse kinematics ``Q = f^-1(X)`` (Eqs 2.8-2.13, Appendix A.1-A.2); centres of
rotation ``x_i = X_i - h_i`` with ``h_i`` from the law of cosines (Eqs 2.17-2.26), given only
the marker distances ``|h_i|`` and the bone lengths; skeletal inverse kinematics
``q = g^-1(x)``; the forward path ``X_hat_i = x_hat_i + h_i`` (Eq 2.27) with the D-H offsets
``d_k(q_k)`` fitted by polynomial regression (Fig 2.6). Closed form and vectorised over
frames. See :func:`thesis_inverse` for the geometry and its choices.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from hand_ocp.kinematics.chains import Chains, circle_point, fe_plane_angle, joint_angle, rotation
from hand_ocp.kinematics.markers import base_pose_from_cluster
from hand_ocp.names import DIGIT_NUMBER, FINGERS

#: Marker roles of the thesis method per digit: (proximal ... distal) as in Fig 2.7.
ROLES = {
    "thumb": ("CMC1", "MCP1", "IP1", "Tip1"),
    **{d: (f"MCP{n}", f"PIP{n}", f"DIP{n}", f"Tip{n}") for d, n in ((d, DIGIT_NUMBER[d]) for d in FINGERS)},
}
#: Joint whose centre each marker is paired with (``h_i`` points from it to the marker).
COR_OF = {"MCP": "mcp_abd", "PIP": "pip_flex", "DIP": "dip_flex", "IP": "ip_ps"}


@dataclass
class ThesisModel:
    """Constants of the thesis method for one hand: bone lengths, ``|h_i|`` and branch signs.

    Attributes
    ----------
    thickness : dict of str -> float
        ``|h_i|`` per marker, m: the distance from the joint centre to the skin marker
        (Algorithm 2.2 input; "joint thickness" in the thesis). ``Tip<n>`` is the nail
        height above the end of the distal phalanx.
    bone_length : dict of str -> float
        Distance between consecutive centres of rotation, m, keyed by the distal joint
        (or ``<digit>_tip``).
    branch : dict of str -> float
        Which of the two law-of-cosines solutions is the joint centre (+1/-1 about the
        plane normal), found on the model at q = 0 so that mirrored hands work.
    e1 : dict of str -> numpy.ndarray
        In-plane distal direction of each 2-DoF joint at zero Ab/Ad (frame coordinates).
    bt_in_parent : tuple
        Placement of the thumb's first joint frame in {BT}, (R, p).
    """

    chains: Chains
    thickness: dict
    bone_length: dict
    branch: dict
    e1: dict
    bt_in_parent: tuple


def thesis_model(hand, thickness=None, marker_set=None):
    """Build :class:`ThesisModel` from the hand (bone lengths from its URDF, which scales
    with hand length through Buchholz et al. 1992) and the marker distances ``|h_i|``.

    Parameters
    ----------
    thickness : dict of str -> float, optional
        ``|h_i|`` per marker name, m; defaults to the distances in the hand's marker set
        (the Table 2.5 radii). Unknown names raise.
    marker_set : list of Marker, optional
        Where the default ``|h_i|`` come from; default ``hand.marker_set``.
    """
    if hand.geometry is None:
        raise ValueError("method='thesis' needs a generated hand (Hand.default or Hand.from_hand_length): it relies on the D-H chains of Table 2.4")
    if hand.pinocchio_model.nq != 26:
        raise ValueError("method='thesis' works on the 26-DoF hand, whose base is {BH}; use method='optimal' for the upper limb")
    ch = Chains(hand)
    markers = {m.name: m for m in (hand.marker_set if marker_set is None else marker_set)}
    missing = [r for roles in ROLES.values() for r in roles if r not in markers] + [c for c in ("BT0", "BTx", "BTy") if c not in markers]
    if missing:
        raise ValueError(f"method='thesis' needs the Fig 2.7 markers in the marker set; it lacks {missing}")
    q0 = np.zeros((1, hand.nq))
    fk = ch.fk(q0)
    X0 = {n: ch.point(fk, m.body, m.position)[0] for n, m in markers.items()}

    def cor(digit, role):
        if role.startswith("Tip"):
            return ch.point(fk, f"{digit}_tip", np.zeros(3))[0]
        return fk[1][ch.id[f"{digit}_{COR_OF[role.rstrip('12345')]}"]][0]

    h, lengths = {}, {}
    for digit, roles in ROLES.items():
        for role in roles[1:] if digit == "thumb" else roles:
            h[role] = float(np.linalg.norm(X0[role] - cor(digit, role)))
        joints = [n for n in hand.joint_names if n.startswith(digit + "_")]
        centres = [fk[1][ch.id[joints[0]]][0]] + [fk[1][ch.id[n]][0] for n in joints[1:]] + [cor(digit, roles[-1])]
        keys = joints[1:] + [f"{digit}_tip"]
        for key, a, b in zip(keys, centres[:-1], centres[1:]):
            if np.linalg.norm(b - a) > 1e-9:
                lengths[key] = float(np.linalg.norm(b - a))
    for name, value in (thickness or {}).items():
        if name not in h:
            raise ValueError(f"thickness given for {name!r}, which is not a joint or tip marker of the thesis method ({sorted(h)})")
        if not (np.isfinite(value) and 0.0 < value < 0.05):
            raise ValueError(f"thickness of {name} must be in (0, 50) mm, got {value * 1e3:g} mm")
        h[name] = float(value)
    model = ThesisModel(ch, h, lengths, {}, {}, (np.eye(3), np.zeros(3)))
    # branch signs and plane references from the model at q = 0 (so mirrored hands work)
    Xb = {n: x[None, :] for n, x in X0.items()}
    model.branch.update(_ThesisSolver(model, Xb, None, calibrate=True).solve().branches)
    return model


def _thumb_frame(model, bt_pose, T):
    """Frame of the thumb's first joint before its rotation, from the identified {BT}
    (Algorithm 2.1), or None to keep the model's."""
    if bt_pose is None:
        return None
    BR, Bp = bt_pose
    MR, Mp = model.bt_in_parent
    return np.broadcast_to(BR @ MR, (T, 3, 3)), np.broadcast_to(BR @ Mp + Bp, (T, 3))


@dataclass
class ThesisSolution:
    """The inverse path of Fig 2.6 on T frames (see :func:`thesis_inverse`).

    Attributes
    ----------
    q : numpy.ndarray, shape (T, nq)
        Skeletal joint angles, rad.
    centres : dict of str -> numpy.ndarray (T, 3)
        Centres of rotation ``x_i`` in {BH}, m, keyed by marker.
    not_closed : dict of str -> numpy.ndarray of bool (T,)
        Frames where a law-of-cosines triangle did not close (cosine clipped), per marker.
    spread : dict of str -> numpy.ndarray (T,)
        In-plane spread of each F/E plane fit, m² (0: the plane is undefined).
    branches : dict of str -> float
        Calibration only: which law-of-cosines solution is the centre at q = 0.
    flipped : dict of str -> numpy.ndarray of bool (T,)
        Frames where the other law-of-cosines solution was chosen, per marker.
    """

    q: np.ndarray
    centres: dict = field(default_factory=dict)
    not_closed: dict = field(default_factory=dict)
    spread: dict = field(default_factory=dict)
    branches: dict = field(default_factory=dict)
    flipped: dict = field(default_factory=dict)


_FLEX_OF = {"cmc_abd": "cmc_flex", "mcp_abd": "mcp_flex", "ip_ps": "ip_flex"}


def _skew(X_m, x, bone):
    """|cos| of the angle between a marker offset ``X_m - x`` and its bone, per frame."""
    a = X_m - x
    return np.abs(np.sum(a * bone, axis=1)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(bone, axis=1))


class _ThesisSolver:
    """One pass of the inverse path over all digits: Ab/Ad planes, law-of-cosines centres,
    ``g^-1``. With ``calibrate`` it runs on the model's own markers at q = 0 and records the
    branch signs and plane references instead of choosing them."""

    def __init__(self, model, X, bt_pose, calibrate=False):
        self.model, self.ch, self.X, self.bt_pose, self.calibrate = model, model.chains, X, bt_pose, calibrate
        self.T = next(iter(X.values())).shape[0]
        self.fk = self.ch.fk(np.zeros((self.T, self.ch.model.nq)))
        self.sol = ThesisSolution(np.zeros((self.T, self.ch.model.nq)))
        self.truth = self._true_centres() if calibrate else {}

    def jid(self, digit, dof):
        return self.ch.id[f"{digit}_{dof}"]

    def child_c(self, j):
        """Reference vector of joint j: its child's centre at zero angle, pre-frame coords."""
        ch = self.ch
        if j in ch.child:
            return ch.P[ch.child[j]][1]
        return ch.frames[ch.model.names[j].split("_")[0] + "_tip"][2]

    def _true_centres(self):
        """The model's centres at q = 0 (calibration)."""
        truth = {}
        for digit, roles in ROLES.items():
            for role in roles:
                if role.startswith("Tip"):
                    truth[role] = self.ch.point(self.fk, f"{digit}_tip", np.zeros(3))
                elif not role.startswith("CMC"):
                    truth[role] = self.fk[1][self.jid(digit, COR_OF[role.rstrip("12345")])].copy()
        return truth

    def plane(self, digit, dof, points, frame=None):
        """Ab/Ad angle of ``dof`` from the F/E plane through ``points`` (Eq 2.10a)."""
        ch, (R, p) = self.ch, self.fk
        j, k = self.jid(digit, dof), self.jid(digit, _FLEX_OF[dof])
        FR, Fp = ch.pre(self.fk, j) if frame is None else frame
        key = f"{digit}_{dof}"
        if self.calibrate:  # in-plane distal direction at zero Ab/Ad, frame F coordinates
            e1 = ch.P[k][0] @ self.child_c(k)
            e1 = e1 - (e1 @ ch.axis[j]) * ch.axis[j]
            self.model.e1[key] = e1 / np.linalg.norm(e1)
        psi, s = fe_plane_angle(FR, Fp, ch.axis[j], self.model.e1[key], points)
        self.sol.q[:, ch.iq[j]] = psi
        R[j], p[j] = FR @ rotation(ch.axis[j], psi), np.broadcast_to(Fp, (self.T, 3))
        self.sol.spread[key] = s
        return psi

    def angle(self, digit, dof, target, origin=None):
        """g^-1 step: the joint angle that points the bone from ``origin`` (its proximal
        centre; default the chain's own joint position) at ``target`` (its distal centre)."""
        ch = self.ch
        j = self.jid(digit, dof)
        FR, Fp = ch.pre(self.fk, j)
        qj = joint_angle(FR, Fp if origin is None else origin, ch.axis[j], self.child_c(j), target)
        self.sol.q[:, ch.iq[j]] = qj
        ch.set_angle(self.fk, j, qj)
        return qj

    def circle(self, key, A, rA, B, rB, plane_of, flip=1.0):
        """Law-of-cosines centre in the F/E plane of ``plane_of`` (``flip = -1``: the other
        solution); returns ``(x, frames that did not close)``. Calibration returns the true
        centre and records which solution it is."""
        digit, dof = plane_of
        FR, o = self.ch.pre(self.fk, self.jid(digit, dof))
        n = np.einsum("tij,j->ti", FR, self.ch.axis[self.jid(digit, dof)])
        if self.calibrate:
            truth = self.truth[key.removesuffix("_cmc")]
            x_plus, _ = circle_point(A, rA, B, rB, o, n, 1.0)
            x_minus, _ = circle_point(A, rA, B, rB, o, n, -1.0)
            self.sol.branches[key] = 1.0 if np.linalg.norm(x_plus - truth) < np.linalg.norm(x_minus - truth) else -1.0
            return truth, np.zeros(self.T, bool)
        return circle_point(A, rA, B, rB, o, n, flip * self.model.branch[key])

    def recorded_circle(self, key, *args):
        x, bad = self.circle(key, *args)
        self.sol.not_closed[key] = bad
        return x

    def thumb(self):
        """Thumb, proximal to distal: {BT} known, each F/E plane once the joints before it are."""
        X, h, L, p = self.X, self.model.thickness, self.model.bone_length, self.fk[1]
        cmc, mcp, ip, tip = ROLES["thumb"]
        self.plane("thumb", "cmc_abd", [X[mcp], X[cmc]], _thumb_frame(self.model, self.bt_pose, self.T))
        x_cmc = p[self.jid("thumb", "cmc_abd")]
        x_mcp = self.recorded_circle(mcp, x_cmc, L["thumb_mcp_abd"], X[mcp], h[mcp], ("thumb", "cmc_flex"))
        self.angle("thumb", "cmc_flex", x_mcp)
        self.plane("thumb", "mcp_abd", [X[ip]])
        x_ip = self.recorded_circle(ip, p[self.jid("thumb", "mcp_abd")], L["thumb_ip_ps"], X[ip], h[ip], ("thumb", "mcp_flex"))
        self.angle("thumb", "mcp_flex", x_ip)
        self.plane("thumb", "ip_ps", [X[tip]])
        x_tip = self.recorded_circle(tip, p[self.jid("thumb", "ip_ps")], L["thumb_tip"], X[tip], h[tip], ("thumb", "ip_flex"))
        self.angle("thumb", "ip_flex", x_tip)
        self.sol.centres.update({mcp: x_mcp, ip: x_ip, tip: x_tip, cmc: x_cmc})

    def _finger_chains(self, digit, anchor, mc_base):
        """Every sign combination of the DIP, PIP and MCP steps, scored by how nearly
        perpendicular the marker offsets stand to their proximal bones."""
        X, h, L = self.X, self.model.thickness, self.model.bone_length
        mcp, pip, dip, tip = ROLES[digit]
        n = (digit, "mcp_flex")
        l_dp, l_mp, l_pp = L[f"{digit}_tip"], L[f"{digit}_dip_flex"], L[f"{digit}_pip_flex"]
        # the nail marker sits |h_Tip| above the end of the distal phalanx: |X_Tip - x_DIP|² = l_DP² + |h_Tip|²
        l_tip = np.hypot(l_dp, h[tip])
        chains = []
        for s_dip in (1.0, -1.0):
            # DIP (Eqs 2.17-2.21): the triangle X_DIP, x_DIP, X_Tip
            x_dip, b_dip = self.circle(dip, X[dip], h[dip], X[tip], l_tip, n, s_dip)
            x_tip, b_tip = self.circle(tip, x_dip, l_dp, X[tip], h[tip], n)
            for s_pip in (1.0, -1.0):
                # PIP (Eqs 2.22-2.25): X_PIP-X_DIP-x_DIP (alpha') and X_PIP-x_PIP-x_DIP (alpha'')
                x_pip, b_pip = self.circle(pip, X[pip], h[pip], x_dip, l_mp, n, s_pip)
                for s_mcp in (1.0, -1.0):
                    # MCP (Eq 2.26): X_MCP-X_PIP-x_PIP and X_MCP-x_MCP-x_PIP
                    x_mcp, b_mcp = self.circle(mcp, X[mcp], h[mcp], x_pip, l_pp, n, s_mcp)
                    score = _skew(X[dip], x_dip, x_dip - x_pip) + _skew(X[pip], x_pip, x_pip - anchor) + _skew(X[mcp], x_mcp, anchor - mc_base)
                    chains.append(((s_dip, s_pip, s_mcp), (x_dip, x_tip, x_pip, x_mcp), (b_dip, b_tip, b_pip, b_mcp), score))
                    if self.calibrate:
                        return chains
        return chains

    def _choose_chain(self, digit, chains):
        """Per frame, the chain with the lowest score; records its unclosed and flipped steps."""
        mcp, pip, dip, tip = ROLES[digit]
        score = np.stack([c[3] for c in chains])
        best = np.argmin(np.where(np.isnan(score), np.inf, score), axis=0)
        frames = np.arange(self.T)
        centres = [np.stack([c[1][i] for c in chains])[best, frames] for i in range(4)]
        for i, key in enumerate((dip, tip, pip, mcp)):
            self.sol.not_closed[key] = np.stack([c[2][i] for c in chains])[best, frames]
        for i, key in enumerate((dip, pip, mcp)):
            signs = np.array([c[0][i] for c in chains])[best]
            self.sol.flipped[key] = (signs < 0) & np.isfinite(score).all(axis=0)
        return centres

    def finger(self, digit):
        """Fingers 2-5, distal to proximal (§2.2.1 C), after the CMC step of digits 4-5.

        Each law-of-cosines step has two solutions (the sign of the arccos). The one of the
        thesis' sums (alpha' + alpha'', Eq 2.24) holds while the marker offset is not yet
        parallel to the next bone: below 90° PIP or MCP flexion and, with the nail marker,
        about 68° DIP flexion; past that the other one does. Both are kept, and per frame the
        chain is chosen whose marker offsets stand most nearly perpendicular to their
        proximal bones (markers over the bone heads, Fig 2.4), the metacarpal and the MCP
        centre being known (fixed in {BH} for digits 2-3, from the CMC step for 4-5).
        """
        X, h, L, p = self.X, self.model.thickness, self.model.bone_length, self.fk[1]
        mcp, pip, dip, tip = ROLES[digit]
        if digit in ("ring", "little"):  # CMC4/5 (palm arc): plane and depth from the MCP marker
            self.plane(digit, "cmc_abd", [X[mcp]])
            x_cmc = p[self.jid(digit, "cmc_abd")]
            x_mcp_prox = self.recorded_circle(mcp + "_cmc", x_cmc, L[f"{digit}_mcp_abd"], X[mcp], h[mcp], (digit, "cmc_flex"))
            self.angle(digit, "cmc_flex", x_mcp_prox)
            anchor, mc_base = x_mcp_prox, x_cmc
        else:  # the MCP centre and the metacarpal, known
            anchor = p[self.jid(digit, "mcp_abd")]
            mc_base = self.ch.point(self.fk, f"{digit}_metacarpal", np.zeros(3))
        self.plane(digit, "mcp_abd", [X[pip], X[dip], X[tip]])
        chains = self._finger_chains(digit, anchor, mc_base)
        if self.calibrate:
            x_dip, x_tip, x_pip, x_mcp = chains[0][1]
        else:
            x_dip, x_tip, x_pip, x_mcp = self._choose_chain(digit, chains)
        # skeletal inverse kinematics g^-1 (Eq 2.14d), analogous to Eqs 2.10-2.13
        self.angle(digit, "mcp_flex", x_pip, anchor)
        self.angle(digit, "pip_flex", x_dip, x_pip)
        self.angle(digit, "dip_flex", x_tip, x_dip)
        self.sol.centres.update({mcp: x_mcp, pip: x_pip, dip: x_dip, tip: x_tip})

    def solve(self):
        self.thumb()
        for digit in FINGERS:
            self.finger(digit)
        return self.sol


def surface_inverse(model, X, bt_pose=None):
    """Surface inverse kinematics ``Q = f^-1(X)`` (Eq 2.4d; Eqs 2.8-2.13, Appendix A.1-A.2).

    The surface D-H chains of Table 2.3 are the skeletal ones with the frames placed on the
    landmarks: ``a_k`` is the landmark distance ``|L|`` and ``D_k`` the measured offset
    along ``z_k``. Frame {0} is {BT} for the thumb (A.1), {B} at the CMC centre for the
    4th-5th digits (A.2) and the MCP landmark for the 2nd-3rd digits (Eq 2.9). Angles are in
    the sign convention of ``q``. Returns ``Q`` (T, 26), rad.
    """
    ch = model.chains
    T = next(iter(X.values())).shape[0]
    Q = np.zeros((T, ch.model.nq))
    fk = ch.fk(Q)
    ex = np.array([1.0, 0.0, 0.0])
    steps = {
        "thumb": ((("cmc_abd", "cmc_flex"), "MCP1"), (("mcp_abd", "mcp_flex"), "IP1"), (("ip_ps", "ip_flex"), "Tip1")),
        "index": ((("mcp_abd", "mcp_flex"), "PIP2"), (("pip_flex",), "DIP2"), (("dip_flex",), "Tip2")),
        "middle": ((("mcp_abd", "mcp_flex"), "PIP3"), (("pip_flex",), "DIP3"), (("dip_flex",), "Tip3")),
        "ring": ((("cmc_abd", "cmc_flex"), "MCP4"), (("mcp_abd", "mcp_flex"), "PIP4"), (("pip_flex",), "DIP4"), (("dip_flex",), "Tip4")),
        "little": ((("cmc_abd", "cmc_flex"), "MCP5"), (("mcp_abd", "mcp_flex"), "PIP5"), (("pip_flex",), "DIP5"), (("dip_flex",), "Tip5")),
    }
    for digit, chain in steps.items():
        first = ch.id[f"{digit}_{chain[0][0][0]}"]
        FR, Fp = ch.pre(fk, first)
        if digit == "thumb" and bt_pose is not None:
            FR, Fp = _thumb_frame(model, bt_pose, T)
        if digit in ("index", "middle"):
            Fp = X[ROLES[digit][0]]  # origin at the MCP landmark (Eq 2.9)
        for dofs, target in chain:
            if len(dofs) == 2:
                j = ch.id[f"{digit}_{dofs[0]}"]
                k = ch.id[f"{digit}_{dofs[1]}"]
                e1 = ch.P[k][0] @ ex
                e1 = e1 - (e1 @ ch.axis[j]) * ch.axis[j]
                psi, _ = fe_plane_angle(FR, Fp, ch.axis[j], e1 / np.linalg.norm(e1), [X[target]])
                Q[:, ch.iq[j]] = psi
                FR = FR @ rotation(ch.axis[j], psi) @ ch.P[k][0]
                j = k
            else:
                j = ch.id[f"{digit}_{dofs[0]}"]
            Q[:, ch.iq[j]] = joint_angle(FR, Fp, ch.axis[j], ex, X[target])
            FR = FR @ rotation(ch.axis[j], Q[:, ch.iq[j]])
            Fp = X[target]
            if j in ch.child:
                FR = FR @ ch.P[ch.child[j]][0]
    return Q


def bt_from_cluster(X_bh, names, marker_set, frames=None):
    """``BH_T_BT`` from the BT cluster (Algorithm 2.1 lines 9-12), averaged over ``frames``.

    The thesis identifies ``BH_R_BT`` once, in the reference posture (Task S1), and keeps it.
    Here the per-frame rotations (Gram-Schmidt, as for {BH}) are averaged and projected back
    on SO(3); the origin follows from BT0 and its position in {BT}.

    Returns
    -------
    (R, p) : numpy.ndarray (3, 3), (3,)
    """
    idx = {n: i for i, n in enumerate(names)}
    known = {m.name: m for m in marker_set}
    if not {"BT0", "BTx", "BTy"} <= set(idx):
        return None
    sel = slice(None) if frames is None else frames
    X0, Xx, Xy = (X_bh[sel, idx[n]] for n in ("BT0", "BTx", "BTy"))
    ok = np.isfinite(X0).all(axis=1) & np.isfinite(Xx).all(axis=1) & np.isfinite(Xy).all(axis=1)
    if not ok.any():
        raise ValueError("the BT cluster (BT0, BTx, BTy) is not visible in any reference frame; {BT} cannot be identified (Algorithm 2.1)")
    B = base_pose_from_cluster(X0[ok], Xx[ok], Xy[ok], np.zeros(3))
    U, _, Vt = np.linalg.svd(B[:, :3, :3].mean(axis=0))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return R, X0[ok].mean(axis=0) - R @ known["BT0"].position


@dataclass
class ThesisInverse:
    """What :func:`thesis_inverse` returns.

    Attributes
    ----------
    q : numpy.ndarray, shape (T, nq)
        Skeletal angles, rad (NaN for the angles that need a missing marker).
    surface_q : numpy.ndarray, shape (T, nq)
        Surface joint configuration ``Q`` (Eq 2.4d), rad.
    centres : dict of str -> numpy.ndarray (T, 3)
        Centres of rotation in {BH}, m, keyed by marker.
    dh_offsets : dict of str -> numpy.ndarray
        Polynomial coefficients of the fitted ``d_k(q_k)``, m, keyed by joint.
    dz : dict of int -> numpy.ndarray (T,)
        The fitted offsets per frame, m, keyed by Pinocchio joint id.
    singular : dict of str -> numpy.ndarray
        Frame indices keyed by ``"<kind>:<where>"`` codes; :func:`singular_message` words them.
    model : ThesisModel
    """

    q: np.ndarray
    surface_q: np.ndarray
    centres: dict
    dh_offsets: dict
    dz: dict
    singular: dict
    model: ThesisModel


def thesis_inverse(hand, X_bh, names, thickness=None, bt_reference=None, d_fit_degree=2, marker_set=None):
    """The thesis' surface-to-skeleton mapping (Algorithm 2.2 and the forward path of Fig 2.6).

    Geometry and choices
        * Every 2-DoF joint (finger MCP, CMC4/5, thumb CMC, MCP and IP) is an Ab/Ad axis
          followed by a perpendicular F/E axis. The F/E plane is the plane through the Ab/Ad
          axis containing the distal landmarks (Eq 2.10a; least squares over the PIP, DIP and
          Tip landmarks of a finger).
        * Fingers 2-5, distal to proximal as in §2.2.1 C: ``x_DIP`` from the triangle
          X_DIP-x_DIP-X_Tip (Eqs 2.17-2.21), ``x_PIP`` from X_PIP-x_PIP-x_DIP (Eqs 2.22-2.25),
          ``x_MCP`` from X_MCP-x_MCP-x_PIP (Eq 2.26), each solved by the law of cosines in
          the plane. As printed, Eqs 2.20 and 2.24 write the surface lengths ``L`` where the
          triangle needs the skeletal ones ``l``; we use the triangles' sides. The unit vector
          ``e_h`` is built as a rotation in the plane, which equals the 2x2 solve of
          Eq 2.19/2.23 where that matrix is invertible and stays defined where it is not
          (collinear surface segments, ``Q_k = 0``).
        * Each law-of-cosines step has two solutions (the sign of the arccos). The thesis'
          sums (alpha' + alpha'') pick the one that holds below 90° PIP/MCP flexion; past it
          the other one holds. Both are evaluated and, per frame, the chain is kept whose
          marker offsets stand most nearly perpendicular to their proximal bones (markers
          over the bone heads, Fig 2.4); frames on the other solution are reported.
        * The MCP centre of Eq 2.26 is reported; the F/E angles use the known MCP centre (the
          metacarpal head, fixed in {BH} for digits 2-3, from the CMC step for 4-5), because
          Eq 2.26 is ill-conditioned toward 90° MCP flexion.
        * CMC4/5 and the thumb, proximal to distal: the centre of the base joint is known
          (the CMC centre in {BH}; {BT} from the BT cluster, Algorithm 2.1), and each thumb
          F/E plane is known only once the proximal joints are solved (the thesis solves the
          thumb CoRs in its own frames T1, T3, T5 for the same reason).
        * ``g^-1`` then solves the skeletal D-H chain (Table 2.4) from the centres,
          analogous to Eqs 2.10-2.13 (written with ``atan2`` and no division by
          ``cos Q_1``).
        * The forward path (Eq 2.27) evaluates the D-H chain with ``d_k(q_k)``, a polynomial
          of degree ``d_fit_degree`` fitted to the measured out-of-plane offsets of the DIP
          and tip landmarks (the d_3, d_4 / d_5, d_6 of Table 2.4).

    Parameters
    ----------
    X_bh : numpy.ndarray, shape (T, n, 3)
        Markers in {BH}, m (NaN where missing).
    names : list of str
    thickness : dict of str -> float, optional
        ``|h_i|`` per marker, m (default: the model's marker set).
    bt_reference : slice or array of int, optional
        Frames of the reference posture used to identify {BT} (default: all frames).
    d_fit_degree : int or None
        Degree of the ``d_k(q_k)`` polynomials (None: no fit).
    marker_set : list of Marker, optional
        Marker placement (default ``hand.marker_set``): the default ``|h_i|`` and the BT
        cluster's position in {BT}.

    Returns
    -------
    ThesisInverse
    """
    marker_set = hand.marker_set if marker_set is None else marker_set
    model = thesis_model(hand, thickness, marker_set)
    idx = {n: i for i, n in enumerate(names)}
    needed = [r for roles in ROLES.values() for r in roles]
    absent = [r for r in needed if r not in idx]
    if absent:
        raise ValueError(f"method='thesis' needs the Fig 2.7 markers; missing {absent} (map custom labels with marker_map=...)")
    X = {r: X_bh[:, idx[r]] for r in needed}
    bt = bt_from_cluster(X_bh, names, marker_set, bt_reference)
    if bt is not None:
        j0 = model.chains.id["thumb_cmc_abd"]
        MR, Mp = model.chains.P[j0]
        _, BR, Bp = model.chains.frames["thumb_base"]
        model = replace(model, bt_in_parent=(BR.T @ MR, BR.T @ (Mp - Bp)))
    sol = _ThesisSolver(model, X, bt).solve()
    Q = surface_inverse(model, X, bt)
    singular = _singular_frames(sol, Q, hand.joint_names)
    dz, coeffs = _fit_dh_offsets(model.chains, sol.q, X, d_fit_degree)
    return ThesisInverse(sol.q, Q, sol.centres, coeffs, dz, singular, model)


#: Messages of the singular cases, by the kind of a :attr:`ThesisInverse.singular` code.
SINGULAR_MESSAGES = {
    "not_closed": "law of cosines does not close at {where} (clipped)",
    "other_solution": "other law-of-cosines solution at {where} (its marker offset is past parallel to the next bone)",
    "plane_undefined": "F/E plane of {where} undefined (landmarks on the Ab/Ad axis)",
    "eq_2_19_singular": "Eq 2.19 matrix singular at {where} (collinear surface segments; e_h by in-plane rotation)",
    "eq_2_23_singular": "Eq 2.23 matrix singular at {where} (collinear surface segments; e_h by in-plane rotation)",
}


def singular_message(code):
    """The sentence for a singular-case code ``"<kind>:<where>"``, e.g. ``"not_closed:DIP2"``."""
    kind, _, where = code.partition(":")
    return SINGULAR_MESSAGES[kind].format(where=where)


def _singular_frames(sol, Q, joint_names):
    """``{"<kind>:<where>": frame indices}`` of every singular or unusual case."""
    singular = {}
    for kind, flags in (("not_closed", sol.not_closed), ("other_solution", sol.flipped)):
        for key, bad in flags.items():
            if bad.any():
                singular[f"{kind}:{key}"] = np.nonzero(bad)[0]
    for key, s in sol.spread.items():
        low = np.nonzero(s < 1e-8)[0]
        if low.size:
            singular[f"plane_undefined:{key}"] = low
    for digit in FINGERS:
        for kind, dof in (("eq_2_19_singular", "dip_flex"), ("eq_2_23_singular", "pip_flex")):
            low = np.nonzero(np.abs(np.sin(Q[:, joint_names.index(f"{digit}_{dof}")])) < 1e-3)[0]
            if low.size:
                singular[f"{kind}:{digit}_{dof}"] = low
    return singular


def _fit_dh_offsets(ch, q, X, degree):
    """Forward path: ``d_k(q_k)`` of Table 2.4 fitted to the out-of-plane landmark offsets
    (Fig 2.6); returns ``({joint id: d (T,)}, {joint: polynomial coefficients})``, m."""
    dz, coeffs = {}, {}
    if degree is None:
        return dz, coeffs
    R, p = ch.fk(np.nan_to_num(q))
    for digit in FINGERS:
        _, _, dip, tip = ROLES[digit]
        below = 0.0
        for dof, marker in (("pip_flex", dip), ("dip_flex", tip)):
            j = ch.id[f"{digit}_{dof}"]
            z = np.sum((X[marker] - p[j]) * R[j][:, :, 2], axis=1) - below
            qj = q[:, ch.iq[j]]
            ok = np.isfinite(z) & np.isfinite(qj)
            if ok.sum() > degree + 1:
                span = np.ptp(qj[ok])  # a joint that hardly moves gets a constant offset
                c = np.polyfit(qj[ok], z[ok], degree if span > 0.05 else 0)
                coeffs[f"{digit}_{dof}"] = c
                dz[j] = np.polyval(c, np.nan_to_num(qj))
                below = below + dz[j]
    return dz, coeffs
