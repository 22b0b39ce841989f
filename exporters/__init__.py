"""Exporters: the tree IR as Python, C, SMT-LIB, rules and pictures.

Installed as :mod:`romanesco.exporters`. Each target is a walk over the IR
plus a syntax table for its language; the targets arrive with the exporters
issue.
"""
