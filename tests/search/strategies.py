"""Random small search instances: the generator ``romanesco verify search`` uses.

It lives in :mod:`romanesco.verify.search_checks` so that the command and
these tests draw the same instances.
"""

from romanesco.verify.search_checks import MAX_TREES, Instance, instances

__all__ = ["MAX_TREES", "Instance", "instances"]
