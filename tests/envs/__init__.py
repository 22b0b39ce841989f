"""Tests of romanesco.envs (a package, so its module names cannot clash with other folders)."""
