"""A checkout maps cfindi.mock/cfindi.ui to its top-level mock/ and ui/ folders."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import cfindi

ROOT = Path(cfindi.__file__).resolve().parents[1]


def test_subpackages_resolve_to_the_checkout_folders() -> None:
    """(A source-tree test: `dev.py installed` does not run it against the wheel.)"""
    for name, folder in cfindi.CHECKOUT_FOLDERS.items():
        spec = importlib.util.find_spec(name)
        assert spec is not None and Path(spec.origin) == ROOT / folder / "__init__.py"
    assert importlib.util.find_spec("cfindi.mock.server").origin == str(ROOT / "mock" / "server.py")
    assert importlib.util.find_spec("cfindi.nothing_there") is None


def test_an_editable_install_of_another_tree_does_not_mix_trees(tmp_path: Path) -> None:
    """A checkout on PYTHONPATH next to an editable install of another tree (git worktrees
    sharing one venv): cfindi.mock/cfindi.ui come from the checkout cfindi was imported from.
    The other tree's finder is built as setuptools' editable finder works (appended to
    sys.meta_path at interpreter start, mapping the full subpackage names)."""
    other = tmp_path / "other"
    for folder in ("mock", "ui"):
        (other / folder).mkdir(parents=True)
        (other / folder / "__init__.py").write_text("WRONG_TREE = True\n")
    prog = f"""
import importlib.util, sys
MAPPING = {{"cfindi.mock": {str(other / "mock")!r}, "cfindi.ui": {str(other / "ui")!r}}}
class EditableFinder:
    @classmethod
    def find_spec(cls, fullname, path=None, target=None):
        if fullname in MAPPING:
            init = MAPPING[fullname] + "/__init__.py"
            return importlib.util.spec_from_file_location(
                fullname, init, submodule_search_locations=[MAPPING[fullname]])
        return None
sys.meta_path.append(EditableFinder)
sys.path.insert(0, {str(ROOT)!r})
import cfindi.mock, cfindi.ui
print(cfindi.__file__); print(cfindi.mock.__file__); print(cfindi.ui.__file__)
"""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True,
                         cwd=tmp_path, timeout=60, check=True).stdout.split()
    assert [Path(p) for p in out] == [ROOT / "cfindi" / "__init__.py", ROOT / "mock" / "__init__.py",
                                       ROOT / "ui" / "__init__.py"]
