"""Broccoli's comparison tolerance, the one home of the constant.

Broccoli's code compares with an absolute slack: ``x >= t`` passes when
``x > t or |x - t| < TOLERANCE``. Its tree predicate
(:mod:`romanesco.tree`) and its environments' interval tests
(:func:`romanesco.envs.kernel.within`) both read it from here.

Examples
--------
>>> TOLERANCE
1e-06
"""

__all__ = ["TOLERANCE"]

TOLERANCE = 1e-6
