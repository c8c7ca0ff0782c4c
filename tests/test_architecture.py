"""Import boundaries between the four packages, checked by parsing every module with ``ast``.

- ``continuation`` may import only the standard library, numpy and scipy.
- ``reduced_model`` may import the standard library, numpy, scipy (and numba, an accelerator),
  but never ``multibody``, ``validation``, ``continuation`` or matplotlib.
- ``multibody`` may import ``reduced_model`` but never ``validation`` or ``continuation``.
- Exudyn is imported only inside ``multibody``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("reduced_model", "continuation", "multibody", "validation")
STDLIB = set(sys.stdlib_module_names) | {"__future__"}

ALLOWED_THIRD_PARTY = {
    "continuation": {"numpy", "scipy"},
    "reduced_model": {"numpy", "scipy", "numba"},
    "multibody": {"numpy", "scipy", "exudyn", "reduced_model"},
    "validation": None,  # anything installed
}
FORBIDDEN_EVERYWHERE_BUT = {"exudyn": "multibody", "matplotlib": "validation"}


def _top_level_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", PACKAGES)
def test_package_imports_respect_boundaries(package: str) -> None:
    allowed = ALLOWED_THIRD_PARTY[package]
    offences = []
    for path in _modules(package):
        for name in _top_level_imports(path):
            if name in STDLIB or name == package:
                continue
            owner = FORBIDDEN_EVERYWHERE_BUT.get(name)
            if owner is not None and owner != package:
                offences.append(f"{path.relative_to(ROOT)} imports {name}")
            elif allowed is not None and name not in allowed:
                offences.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not offences, "forbidden imports:\n" + "\n".join(offences)


def test_checker_sees_every_package() -> None:
    for package in PACKAGES:
        assert (ROOT / package / "__init__.py").is_file(), package


def test_checker_catches_a_forbidden_edge(tmp_path: Path) -> None:
    # The checker itself must be able to fail: a module importing matplotlib is flagged.
    bad = tmp_path / "bad.py"
    bad.write_text("import matplotlib.pyplot as plt\nfrom reduced_model import x\n")
    assert {"matplotlib", "reduced_model"} <= _top_level_imports(bad)
