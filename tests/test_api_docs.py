"""kneelib's docstrings as its API reference: every public function and class shows an example, every module is on a page.

The examples themselves run with the doctests (``pytest --doctest-modules``, pytest.ini); these tests check that none
is missing. "Public" means a module-level ``def`` or ``class`` whose name does not start with an underscore, in any
module of the package (``__main__`` and the Sphinx extensions included). Methods, properties and dataclass fields
are covered by their class's example and not checked one by one. The API pages (``book/api/*.md``) document each
module with ``.. automodule::`` (Sphinx autodoc), so a module missing from them would be missing from the site.
"""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "kneelib"
API = ROOT / "book" / "api"


def module_name(path):
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def public_definitions(path):
    """(name, docstring) of the module-level functions and classes of a file whose names do not start with ``_``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return [(node.name, ast.get_docstring(node) or "") for node in tree.body
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and not node.name.startswith("_")]


def test_the_scan_finds_the_package_and_its_public_api():
    assert {"kneelib", "kneelib.spatial", "kneelib.sim.rehab", "kneelib.viz.sphinx_api"} <= set(MODULES)
    names = {name for name, _ in public_definitions(MODULES["kneelib.calibration.payload"])}
    assert {"identify_payload", "compensate", "Payload"} <= names


@pytest.mark.parametrize("module", sorted(MODULES))
def test_every_public_function_and_class_has_a_docstring_with_an_example(module):
    undocumented = [name for name, doc in public_definitions(MODULES[module]) if not doc.strip()]
    without_example = [name for name, doc in public_definitions(MODULES[module]) if doc.strip() and ">>>" not in doc]
    assert not undocumented, f"{module}: no docstring: {undocumented}"
    assert not without_example, f"{module}: no '>>>' example in the docstring of: {without_example}"


def documented_modules():
    """Modules named by an ``.. automodule::`` directive on the API pages, with the page that names them."""
    found = {}
    for page in sorted(API.glob("*.md")):
        for name in re.findall(r"^\.\. automodule::\s*(\S+)\s*$", page.read_text(encoding="utf-8"), flags=re.M):
            found.setdefault(name, []).append(page.name)
    return found


def test_every_module_is_documented_once_on_the_api_pages():
    found = documented_modules()
    missing = sorted(set(MODULES) - set(found))
    unknown = sorted(set(found) - set(MODULES))
    twice = {name: pages for name, pages in found.items() if len(pages) > 1}
    assert not missing, f"modules with no automodule directive in book/api/*.md: {missing}"
    assert not unknown, f"book/api/*.md documents modules that do not exist: {unknown}"
    assert not twice, twice


def test_the_api_pages_are_in_the_table_of_contents():
    toc = (ROOT / "book" / "_toc.yml").read_text(encoding="utf-8")
    listed = set(re.findall(r"file:\s*(api/\S+)", toc))
    assert listed == {f"api/{p.stem}" for p in API.glob("*.md")}


def test_the_api_index_says_what_the_library_is_for_and_cites_both_papers():
    page = (API / "index.md").read_text(encoding="utf-8")
    for task in ("identify_payload", "calibrate_tcp", "registration.register", "reconstruct_arm"):
        assert task in page, task
    assert "{cite:t}`omrcen2002knee`" in page and "{cite:t}`szigeti2020upperlimb`" in page
    for label in ("payload", "tcp", "digitising", "arm-streams"):
        assert f"{{ref}}`{label}`" in page, label
