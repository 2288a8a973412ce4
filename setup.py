"""Package layout (everything else is in pyproject.toml): the checkout's top-level mock/ and
ui/ folders install as the subpackages cfindi.mock and cfindi.ui, so that no top-level name but
``cfindi`` is installed (``mock`` is also a PyPI package; see docs/ARCHITECTURE.md)."""
from setuptools import find_namespace_packages, setup

FOLDERS = {"cfindi.mock": "mock", "cfindi.ui": "ui"}
SKIP = ["*__pycache__*"]

# namespace packages too: data folders such as cfindi/params/data carry package data (*.toml)
packages = find_namespace_packages(include=["cfindi", "cfindi.*"], exclude=SKIP)
for name, folder in FOLDERS.items():
    packages += [name] + [f"{name}.{p}" for p in find_namespace_packages(where=folder, exclude=SKIP)]

setup(packages=packages, package_dir={"cfindi": "cfindi", **FOLDERS})
