"""The Examples sections of the docstrings run, and print what they say."""

import doctest
import importlib
import pkgutil

import pytest

import flexctl
from flexctl._moved import MOVED

#: Every module of the package but the deprecated 0.1 shims (flexctl.batch, ...), which hold no examples.
MODULES = sorted(m.name for m in pkgutil.walk_packages(flexctl.__path__, "flexctl.")
                 if m.name.removeprefix("flexctl.") not in MOVED)


@pytest.mark.parametrize("name", MODULES)
def test_module_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                             verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"


def test_doctests_exist():
    """A guard against the collection silently finding nothing."""
    total = 0
    finder = doctest.DocTestFinder()
    for name in MODULES:
        total += sum(len(t.examples) for t in finder.find(importlib.import_module(name)))
    assert total >= 30, total
