"""Immutable containers for what cached CasADi graphs depend on (no hand_ocp imports).

A ``casadi.Function`` built from a model's constants bakes them in; if those constants could
change afterwards the cached graph would silently disagree with them. Everything such a graph
reads is therefore stored read-only: arrays with the write flag off, mappings as
:class:`FrozenDict`, sequences as tuples.
"""

from __future__ import annotations

import numpy as np


class FrozenDict(dict):
    """A ``dict`` that refuses every change after construction (picklable, JSON-friendly).

    Examples
    --------
    >>> d = FrozenDict(a=1)
    >>> d["a"]
    1
    >>> d["a"] = 2
    Traceback (most recent call last):
    ...
    TypeError: FrozenDict is immutable; build a new one instead
    """

    def _refuse(self, *args, **kwargs):
        raise TypeError(f"{type(self).__name__} is immutable; build a new one instead")

    __setitem__ = __delitem__ = update = pop = popitem = clear = setdefault = _refuse
    __ior__ = _refuse

    def __reduce__(self):
        return (FrozenDict, (dict(self),))

    def __hash__(self):
        return hash(tuple(sorted(self.items(), key=lambda kv: repr(kv[0]))))


def readonly(values, dtype=float):
    """A read-only copy of ``values`` as a numpy array."""
    arr = np.array(values, dtype=dtype)
    arr.setflags(write=False)
    return arr


def freeze(value):
    """Recursively: dict -> FrozenDict, list -> tuple, ndarray -> read-only copy."""
    if isinstance(value, dict):
        return FrozenDict({k: freeze(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(freeze(v) for v in value)
    if isinstance(value, np.ndarray):
        return readonly(value, value.dtype)
    return value
