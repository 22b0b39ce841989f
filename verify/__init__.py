"""Verification: proofs that exports, replays and searches are what they claim.

Installed as :mod:`romanesco.verify`. The checks arrive with the verification
issue.
"""
