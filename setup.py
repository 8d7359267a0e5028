"""The one packaging fact ``pyproject.toml`` cannot state: the package list.

The Hydra config tree stays in the top-level ``conf/`` (its editable source) and ships in the
wheel as the package ``srs_torchrl.conf`` (``package-dir`` in ``pyproject.toml``). Setuptools'
package discovery only finds packages that lie where their names say, so the list is the
discovered ``srs_torchrl*`` packages plus ``srs_torchrl.conf`` and one package per config group;
a new group or subpackage needs no edit here. Everything else is in ``pyproject.toml``.
"""
from setuptools import find_namespace_packages, setup

CONF_PACKAGES = ["srs_torchrl.conf"] + [f"srs_torchrl.conf.{p}" for p in find_namespace_packages(where="conf")]

setup(packages=find_namespace_packages(include=["srs_torchrl*"]) + CONF_PACKAGES)
