"""Folder mapping only: the three source folders become one import name, ``maneuver``."""

from setuptools import find_packages, setup

ROOTS = {"maneuver": "framework", "maneuver.plugins": "plugins", "maneuver.problems": "problems"}
packages = [f"{n}.{s}" if s else n for n, d in ROOTS.items() for s in ["", *find_packages(d)]]
setup(package_dir=ROOTS, packages=packages)
