"""``cached_function``: one named ``casadi.Function`` per model and arguments, built once.

The model is bioptim's ``cache_function``: a ``foo_fun(self, ...)`` method builds its graph on
``casadi.SX`` the first time it is called with given arguments; later calls return the same
object. A ``compiled=True`` argument returns the same graph as generated, compiled C
(:func:`hand_ocp.symbolic.codegen.compiled`), also cached. The graphs depend only on the
instance's immutable constants (see :mod:`hand_ocp.frozen`), so the cache cannot go stale.
"""

from __future__ import annotations

import functools

from hand_ocp.symbolic import codegen


def cached_function(method=None, *, key=None, compilable=False):
    """Decorate a ``*_fun`` method so its Function is built once per instance and arguments.

    Parameters
    ----------
    method : callable
        ``method(self, *args) -> casadi.Function``.
    key : callable, optional
        ``key(self, *args, **kwargs) -> hashable``: the cache key of arguments that are not
        hashable themselves (default: the arguments).
    compilable : bool
        Accept ``compiled=True`` and return the compiled twin of the same graph.
    """
    if method is None:
        return functools.partial(cached_function, key=key, compilable=compilable)

    @functools.wraps(method)
    def wrapper(self, *args, compiled=False, **kwargs):
        if compiled and not compilable:
            raise TypeError(f"{method.__name__}() has no compiled variant")
        cache = self._function_cache
        k = (method.__name__, key(self, *args, **kwargs) if key else (args, tuple(sorted(kwargs.items()))))
        if k not in cache:
            cache[k] = method(self, *args, **kwargs)
        if not compiled:
            return cache[k]
        ck = ("compiled",) + k
        if ck not in cache:
            cache[ck] = codegen.compiled(cache[k])
        return cache[ck]

    return wrapper
