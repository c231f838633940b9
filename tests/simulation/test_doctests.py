"""The examples in the docstrings of the simulation modules run (and stay true)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["drivetrain.tires", "drivetrain.simulation.model", "drivetrain.simulation.simulate",
           "drivetrain.simulation.driver"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    failures, tried = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert tried > 0 and failures == 0
