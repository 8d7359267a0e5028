"""Every docstring example in the package runs."""
from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest
import torch
from tensordict import TensorDict

import srs_torchrl

MODULES = [m.name for m in pkgutil.walk_packages(srs_torchrl.__path__, "srs_torchrl.")
           if not m.name.endswith(("train", "__main__"))]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, extraglobs={"torch": torch, "TensorDict": TensorDict},
                             optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
