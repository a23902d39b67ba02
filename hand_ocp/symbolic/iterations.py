"""Progress from inside one IPOPT solve: an ``iteration_callback`` for ``casadi.nlpsol``.

A trajectory NLP (thousands of frames in one problem) runs for seconds to minutes with no
frame loop to report from. :func:`with_progress` adds CasADi's ``iteration_callback`` option,
which calls ``progress(iteration, None)`` after every IPOPT iteration, 0 first (``None``: the
number of iterations is not known in advance).
"""

from __future__ import annotations

import casadi as ca


class _IterationCallback(ca.Callback):
    """Calls ``report(iteration)``; returns 0 (go on). Keep a reference while the solver lives."""

    def __init__(self, name, nx, ng, np_, report):
        ca.Callback.__init__(self)
        self._sizes = {"x": (nx, 1), "f": (1, 1), "g": (ng, 1), "lam_x": (nx, 1), "lam_g": (ng, 1), "lam_p": (np_, 1)}
        self._report, self.iteration = report, 0
        self.construct(name, {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        rows, cols = self._sizes.get(ca.nlpsol_out(i), (0, 0))
        return ca.Sparsity.dense(rows, cols)

    def eval(self, arg):
        self._report(self.iteration)
        self.iteration += 1
        return [0]


def with_progress(name, nlp, opts, progress):
    """``(solver, callback)``: ``casadi.nlpsol(name, "ipopt", nlp, opts)`` that calls
    ``progress(iteration, None)`` after each IPOPT iteration (no callback if ``progress`` is
    None). Keep ``callback`` referenced for as long as the solver is used.

    Parameters
    ----------
    name : str
    nlp : dict
        ``x``, ``p``, ``f`` and optionally ``g`` (CasADi expressions).
    opts : dict
        nlpsol options.
    progress : callable or None
    """
    if progress is None:
        return ca.nlpsol(name, "ipopt", nlp, opts), None
    sizes = [nlp["x"].numel(), nlp["g"].numel() if "g" in nlp else 0, nlp["p"].numel() if "p" in nlp else 0]
    callback = _IterationCallback(f"{name}_progress", *sizes, lambda k: progress(k, None))
    return ca.nlpsol(name, "ipopt", nlp, {**opts, "iteration_callback": callback}), callback
