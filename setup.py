"""Package discovery, the one part of the build that pyproject.toml cannot state.

The repository keeps ``sim/``, ``policies/`` and ``missions/`` at the top level; installed
as top-level packages they would collide in site-packages, so they map under
``uavbridge.*``. setuptools' ``find`` cannot rename what it finds, so the packages are
found here (every ``__init__.py`` below each root) and renamed; a new subpackage needs no
edit. Everything else is in pyproject.toml.
"""

from setuptools import find_packages, setup

# installed name -> folder in the repository
ROOTS = {"uavbridge": "uavbridge", "uavbridge.sim": "sim",
         "uavbridge.policies": "policies", "uavbridge.missions": "missions"}

packages = []
for name, folder in ROOTS.items():
    packages += [name] + [f"{name}.{sub}" for sub in find_packages(folder)]

setup(package_dir=ROOTS, packages=packages)
