"""Tests of romanesco.tree; a package so that its module names cannot clash with other folders."""
