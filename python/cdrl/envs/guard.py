"""What an env method does when it cannot run: the env was closed, or another thread is
inside the same env.

PyO3 guards each core env with a borrow flag, so two threads in one env never corrupt it;
the second gets PyO3's bare ``RuntimeError: Already borrowed``. :func:`guarded` turns that
into a message that says what happened and what to do.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Concatenate, ParamSpec, TypeVar

P = ParamSpec("P")
R = TypeVar("R")
E = TypeVar("E")

CONCURRENT_USE = "this env is being used from another thread at the same time; use one env per thread"


class ClosedEnvError(RuntimeError):
    """An env method called after ``close()``."""


def guarded(method: Callable[Concatenate[E, P], R]) -> Callable[Concatenate[E, P], R]:
    """Raises :class:`ClosedEnvError` after ``close()``, and a clear ``RuntimeError`` when the
    core env is in use by another thread."""

    @functools.wraps(method)
    def wrapper(self: E, *args: P.args, **kwargs: P.kwargs) -> R:
        if getattr(self, "closed", False):
            raise ClosedEnvError(f"{type(self).__name__}.{method.__name__}() after close()")
        try:
            return method(self, *args, **kwargs)
        except RuntimeError as e:
            if "already borrowed" in str(e).lower() or "already mutably borrowed" in str(e).lower():
                raise RuntimeError(CONCURRENT_USE) from None
            raise

    return wrapper


__all__ = ["CONCURRENT_USE", "ClosedEnvError", "guarded"]
