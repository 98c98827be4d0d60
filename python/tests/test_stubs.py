# The type stubs cover the module: every public name and method, and nothing that is not there.
import ast
import inspect
import pathlib

import semsuper

STUBS = pathlib.Path(semsuper.__file__).with_name("__init__.pyi")
HELPER_TYPES = {"PathLike", "Tracks", "ClassInfo"}  # names the stubs define for annotations


def stub_names():
    tree = ast.parse(STUBS.read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            top.add(node.target.id)
        elif isinstance(node, ast.Assign):
            top.update(t.id for t in node.targets)
        if isinstance(node, ast.ClassDef):
            members[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)} | {
                n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
    return top, members


def test_stubs_match_the_module():
    top, members = stub_names()
    public = {n for n in dir(semsuper) if not n.startswith("_") and not inspect.ismodule(
        getattr(semsuper, n)) and n not in ("annotations", "Any", "Dict", "Iterator", "List",
                                            "Optional")}
    public.add("__version__")
    assert public == top - HELPER_TYPES
    for cls in ("Device", "Camera", "Tracker", "Dataset", "TrackFollower"):
        real = {n for n in dir(getattr(semsuper, cls)) if not n.startswith("_")}
        assert real == members[cls] - {"__init__"} - {n for n in members[cls] if n.startswith("_")}, cls
