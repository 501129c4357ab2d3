"""Packaging: the folders sim/, navigator/, tools/ and assets/ install as clipnav.sim, ...

pyproject.toml holds the metadata; this file only maps the folders under the ``clipnav``
import name (no generic top-level package is installed).
"""

from setuptools import find_packages, setup

FOLDERS = ("sim", "navigator", "tools", "assets")

setup(
    packages=["clipnav"]
    + [f"clipnav.{p}" for f in FOLDERS for p in find_packages(include=[f, f"{f}.*"])],
    package_dir={"clipnav": "clipnav", **{f"clipnav.{f}": f for f in FOLDERS}},
)
