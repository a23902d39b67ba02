"""Model 4, musculotendon dynamics: the rigid-tendon Hill model of thesis §3.2.2 A-B.

With a rigid tendon and zero pennation (Eq 3.19) ``l_m = l_mt - l_t,o`` and
``ldot_m = ldot_mt``; the force of one musculotendon path is (Eq 3.21)

    F_mt = F_max (u f_l^ce(l_m) f_v^ce(u, ldot_m) + f_l^pe(l_m)).

A path with a pennation angle ``alpha_o`` at ``l_m,o`` (an imported OpenSim muscle) keeps a
constant thickness: ``l_m = sqrt((l_mt - l_t,o)^2 + (l_m,o sin alpha_o)^2)``,
``ldot_m = ldot_mt cos alpha`` and ``F_mt = cos alpha F_max (...)`` (:func:`fibre_length_expr`).

with ``F_max = S PCSA`` (Eq 3.22), the piecewise active force-length curve with sigmoid
tails of Eq 3.23 (Hu 2016), the force-velocity curve of Eq 3.25 (Winters 1990) with the
activation-dependent ``ldot_max(u) = 5/2 (u + 1) l_m,o`` per second (Eq 3.26), and the
passive curve of Eq 3.27 (Thelen 2003) with ``k_pe = 5`` and ``eps_m,o = 0.6`` (Thelen's
values, among the thesis' candidates 3/5 and 0.5/0.6). Sign: ``ldot_m > 0`` is lengthening,
which raises the force (eccentric), as Eq 3.25 gives ``f_v(0) = 1``-ish and increases with
``ldot_m``. Tendon slack lengths come from the rest posture (Eq 3.28) and the operating range
check ``0.5 <= l_m / l_m,o <= 1.7`` (Eq 3.29) is :func:`normalised_length_report`.

An ``ideal`` actuator (``F_mt = u F_max``) is available for comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from hand_ocp.frozen import readonly

#: Eq 3.27 shape parameter and passive strain at F_max (Thelen 2003).
K_PE = 5.0
EPS_MO = 0.6


def active_force_length(l_norm):
    """``f_l^ce`` of Eq 3.23 (Hu 2016): normalised active force at normalised length ``l_m / l_m,o``.

    Works on numbers, numpy arrays (via ``casadi.DM``) and ``casadi.SX``.
    """
    x = l_norm
    return ca.if_else(
        x < 0.545,
        0.7 / (1 + ca.exp(-23.3 * (x - 0.545))),
        ca.if_else(
            x < 0.625,
            4.436 * x - 2.0674,
            ca.if_else(
                x < 0.969,
                0.8697 * x + 0.1574,
                ca.if_else(x < 1.032, 1.0, ca.if_else(x < 1.4, -1.9056 * x + 2.965, 0.6 - 0.6 / (1 + ca.exp(-12 * (x - 1.40))))),
            ),
        ),
    )


def max_contraction_velocity(u, l_mo):
    """``ldot_max(u) = 5/2 (u + 1) l_m,o`` (Eq 3.26), m/s."""
    return 2.5 * (u + 1) * l_mo


def force_velocity(u, ldot_m, l_mo):
    """``f_v^ce`` of Eq 3.25 (Winters 1990; Cavallaro et al. 2005); ``ldot_m`` in m/s, > 0 lengthening."""
    return 0.1433 / (0.1074 + ca.exp(-1.3 * ca.sinh(2.8 * ldot_m / max_contraction_velocity(u, l_mo) + 1.64)))


def passive_force_length(l_norm, k_pe=K_PE, eps=EPS_MO):
    """``f_l^pe`` of Eq 3.27: zero below the optimal length, exponential above."""
    return ca.if_else(l_norm >= 1, (ca.exp(k_pe / eps * (l_norm - 1)) - 1) / (math.exp(k_pe) - 1), 0.0)


@dataclass(frozen=True)
class HillParameters:
    """Per-path Hill parameters, SI.

    Attributes
    ----------
    max_isometric_force : numpy.ndarray, shape (n,)
        ``F_max = S PCSA`` (Eq 3.22), N.
    optimal_fiber_length : numpy.ndarray, shape (n,)
        ``l_m,o``, m.
    tendon_slack_length : numpy.ndarray, shape (n,)
        ``l_t,o`` (Eq 3.28), m.
    pennation_angle : numpy.ndarray, shape (n,)
        ``alpha_o`` at ``l_m,o``, rad (0 for the thesis' paths, Eq 3.19): see :func:`fibre_length_expr`.
    passive_fiber_force : numpy.ndarray of float, shape (n,)
        1 where the passive fibre force of Eq 3.27 acts (the default), 0 where it is off
        (OpenSim's ``ignore_passive_fiber_force``; a version-2 muscle file's ``passive_fiber_force = false``).
    """

    max_isometric_force: np.ndarray
    optimal_fiber_length: np.ndarray
    tendon_slack_length: np.ndarray
    pennation_angle: np.ndarray = None
    passive_fiber_force: np.ndarray = None

    def __post_init__(self):
        n = np.shape(self.optimal_fiber_length)
        if self.pennation_angle is None:
            object.__setattr__(self, "pennation_angle", np.zeros(n))
        if self.passive_fiber_force is None:
            object.__setattr__(self, "passive_fiber_force", np.ones(n))
        for name in ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "pennation_angle", "passive_fiber_force"):
            object.__setattr__(self, name, readonly(getattr(self, name)))

    @classmethod
    def from_paths(cls, paths, l_mt_rest, l_mt_range=None, ranged=None):
        """From the muscle file's per-path ``hill`` tables.

        A path whose table gives ``tendon_slack_length`` (an imported OpenSim muscle) keeps it.

        ``l_t,o`` by Eq 3.28 from the lengths at the rest posture ``l_mt_rest`` (n_paths,) m;
        with ``l_mt_range = (l_min, l_max)`` over a posture sample, by
        :func:`operating_range_slack_lengths` instead, for every path or, with ``ranged``
        (bool (n_paths,)), for those paths only.
        """
        missing = [p.name for p in paths if not p.hill]
        if missing:
            raise ValueError(f"paths without Hill parameters in the muscle file: {', '.join(missing[:6])}")
        F = np.array([p.hill["max_isometric_force"] for p in paths])
        l_mo = np.array([p.hill["optimal_fiber_length"] for p in paths])
        given = np.array([p.hill.get("tendon_slack_length", np.nan) for p in paths])
        if l_mt_range is None:
            slack = tendon_slack_lengths(l_mt_rest, l_mo)
        else:
            by_range = operating_range_slack_lengths(*l_mt_range, l_mt_rest, l_mo)[0]
            slack = by_range if ranged is None else np.where(ranged, by_range, tendon_slack_lengths(l_mt_rest, l_mo))
        return cls(F, l_mo, np.where(np.isnan(given), slack, given), np.array([p.hill.get("pennation_angle", 0.0) for p in paths]),
                   np.array([float(p.hill.get("passive_fiber_force", True)) for p in paths]))  # fmt: skip

    def subset(self, index):
        """The parameters of the paths ``index`` (a list of path indices)."""
        return HillParameters(self.max_isometric_force[index], self.optimal_fiber_length[index], self.tendon_slack_length[index], self.pennation_angle[index],
                              self.passive_fiber_force[index])  # fmt: skip


def check_activations(u, n_paths):
    """``u`` as a float array (n_paths,) or (T, n_paths) with every value in [0, 1]."""
    u = np.asarray(u, dtype=float)
    if u.ndim not in (1, 2) or u.shape[-1] != n_paths or not np.all(np.isfinite(u)):
        raise ValueError(f"u must be {n_paths} finite activations in Hand.path_names order (or (T, {n_paths})), got shape {u.shape}")
    if u.min() < 0.0 or u.max() > 1.0:
        raise ValueError(f"activations must lie in [0, 1], got {u.min():.3g} to {u.max():.3g}")
    return u


#: Muscles whose tendon slack lengths the default (``tendon_slack="flexor_range"``) takes from
#: the operating range: the long finger flexors, which Eq 3.28 leaves below 0.5 l_m,o in the
#: composite fist (FDP2-4 at 0.42-0.47).
RANGED_MUSCLES = frozenset({"FDS", "FDP"})

#: Eq 3.29: the physiological range of normalised fibre length.
OPERATING_RANGE = (0.5, 1.7)
#: Postures of the joint sample used to calibrate tendon slack lengths and to check Eq 3.29.
JOINT_SAMPLE_SIZE = 10_000
JOINT_SAMPLE_SEED = 0


def joint_sample(lower, upper, n=JOINT_SAMPLE_SIZE, seed=JOINT_SAMPLE_SEED, sweep=25):
    """Postures over the whole range of motion, jointly: every DoF swept alone (``sweep``
    angles), all DoFs at their lower and at their upper limits together, and ``n`` seeded
    uniform postures within the limits. Shape (nq * sweep + 2 + n, nq), rad."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    nq = lower.size
    sweeps = np.zeros((nq * sweep, nq))
    for j in range(nq):
        sweeps[j * sweep : (j + 1) * sweep, j] = np.linspace(lower[j], upper[j], sweep)
    return np.concatenate([sweeps, lower[None, :], upper[None, :], np.random.default_rng(seed).uniform(lower, upper, size=(n, nq))])


def length_span(length_fun, lower, upper):
    """``(l_min, l_max)`` (n_paths,) m of a length Function over :func:`joint_sample`."""
    q = joint_sample(lower, upper)
    lengths = np.asarray(length_fun.map(q.shape[0]).call([q.T])[0].full())
    return lengths.min(axis=1), lengths.max(axis=1)


def operating_range_slack_lengths(l_mt_min, l_mt_max, l_mt_rest, optimal_fiber_length, band=OPERATING_RANGE):
    """Tendon slack lengths that keep Eq 3.29 over a posture sample, closest to Eq 3.28.

    For a rigid tendon ``l_m = l_mt - l_t,o``, so ``low <= l_m / l_m,o <= high`` over the
    sample holds iff ``l_max - high l_m,o <= l_t,o <= l_min - low l_m,o``. Within that interval
    the value nearest the thesis' rest calibration (Eq 3.28, ``l_m = l_m,o`` at rest, no
    passive fibre force at rest) is taken -- the alternative the thesis names (Murray et al.
    2000; Holzbaur et al. 2005: use the physiological range). Where the interval is empty (the
    path's excursion over the sample exceeds ``(high - low) l_m,o``) no slack length can do
    it; the midpoint, which exceeds both bounds equally, is taken and ``feasible`` is False.

    Returns
    -------
    l_to : numpy.ndarray, shape (n,)
        m.
    feasible : numpy.ndarray of bool, shape (n,)
    """
    low, high = band
    l_mo = np.asarray(optimal_fiber_length, float)
    lo_bound, hi_bound = np.asarray(l_mt_max, float) - high * l_mo, np.asarray(l_mt_min, float) - low * l_mo
    feasible = lo_bound <= hi_bound
    rest = tendon_slack_lengths(l_mt_rest, l_mo)
    return np.where(feasible, np.clip(rest, lo_bound, np.maximum(lo_bound, hi_bound)), 0.5 * (lo_bound + hi_bound)), feasible


def tendon_slack_lengths(l_mt_rest, optimal_fiber_length):
    """``l_t,o = l_mt(q_rest) - l_m,o`` so that ``l_m / l_m,o = 1`` at rest (Eq 3.28), m."""
    return np.asarray(l_mt_rest, float) - np.asarray(optimal_fiber_length, float)


def fibre_length_expr(l_mt, params):
    """Fibre lengths and the cosines of their pennation, ``(l_m, cos alpha)``, SX (n, 1) each.

    Rigid tendon, constant muscle thickness ``h = l_m,o sin alpha_o`` (as OpenSim's rigid-tendon
    muscles have it): ``l_m cos alpha = l_mt - l_t,o`` and ``l_m sin alpha = h``, so
    ``l_m = sqrt((l_mt - l_t,o)^2 + h^2)``. With ``alpha_o = 0`` (the thesis, Eq 3.19a)
    ``l_m = l_mt - l_t,o`` and ``cos alpha = 1`` exactly.
    """
    along = l_mt - ca.DM(params.tendon_slack_length)
    lengths, cosines = [], []
    for i, alpha in enumerate(np.asarray(params.pennation_angle, float)):
        if alpha == 0.0:
            lengths.append(along[i])
            cosines.append(ca.SX(1))
        else:
            l_m = ca.sqrt(along[i] ** 2 + (params.optimal_fiber_length[i] * np.sin(alpha)) ** 2)
            lengths.append(l_m)
            cosines.append(along[i] / l_m)
    return ca.vertcat(*lengths), ca.vertcat(*cosines)


def normalised_fibre_length(l_mt, params):
    """``l_m / l_m,o`` (Eqs 3.19a, 3.24; with pennation, :func:`fibre_length_expr`), SX."""
    return fibre_length_expr(l_mt, params)[0] / ca.DM(params.optimal_fiber_length)


def muscle_force_expr(u, l_mt, ldot_mt, params, model="hill"):
    """Musculotendon forces ``F_mt`` (Eq 3.21), N, as a CasADi expression.

    Parameters
    ----------
    u : casadi.SX, shape (n, 1)
        Activations in [0, 1].
    l_mt, ldot_mt : casadi.SX, shape (n, 1)
        Musculotendon lengths (m) and their rates (m/s, Eq 3.16).
    params : HillParameters
    model : {"hill", "ideal"}
        ``ideal``: ``F = u F_max``.
    """
    F_max = ca.DM(params.max_isometric_force)
    if model == "ideal":
        return F_max * u
    if model != "hill":
        raise ValueError(f"model must be 'hill' or 'ideal', got {model!r}")
    if np.isnan(params.optimal_fiber_length).any():
        raise ValueError("some paths have no optimal_fiber_length (a version-2 muscle file may leave it out): only model='ideal' applies")
    l_mo = ca.DM(params.optimal_fiber_length)
    l_m, cosine = fibre_length_expr(l_mt, params)
    l_norm = l_m / l_mo  # Eqs 3.19a, 3.24
    out = []
    for i in range(u.shape[0]):
        fl = active_force_length(l_norm[i])
        fv = force_velocity(u[i], cosine[i] * ldot_mt[i], l_mo[i])  # Eq 3.19b: ldot_m = ldot_mt cos alpha
        passive = passive_force_length(l_norm[i]) if params.passive_fiber_force[i] else 0.0
        out.append(cosine[i] * F_max[i] * (u[i] * fl * fv + passive))
    return ca.vertcat(*out)


def force_derivatives_fun(params, model="hill"):
    """``hand_ocp_force(u, l_mt, ldot_mt) -> (F_mt, dF_mt/du, d2F_mt/du2)``, each (n, 1), N.

    Each path's force depends on its own activation only (Eq 3.21), so both derivatives are
    diagonal and given as vectors; the compiled frame solver (:mod:`hand_ocp.symbolic.frame_qp`)
    evaluates them. Exact AD of :func:`muscle_force_expr`.
    """
    n = len(params.max_isometric_force)
    u, l_mt, ldot_mt = ca.SX.sym("u", n), ca.SX.sym("l_mt", n), ca.SX.sym("ldot_mt", n)
    F = muscle_force_expr(u, l_mt, ldot_mt, params, model)
    dF = ca.diag(ca.jacobian(F, u))
    return ca.Function("hand_ocp_force", [u, l_mt, ldot_mt], [F, dF, ca.diag(ca.jacobian(dF, u))], ["u", "l_mt", "ldot_mt"], ["F", "dF", "d2F"])


def normalised_length_report(names, l_norm_min, l_norm_max, rest, low=0.5, high=1.7):
    """Rows (name, min, max, at rest, within) of the Eq 3.29 check."""
    return [
        (n, float(a), float(b), float(r), bool(a >= low - 1e-12 and b <= high + 1e-12))
        for n, a, b, r in zip(names, l_norm_min, l_norm_max, rest)
    ]
