"""The type stub (``_native.pyi``) against the compiled module: the same public names, and
for every function and method the same parameters, kinds and defaults; properties where the
module has getters. mypy --strict over the examples and the package."""

from __future__ import annotations

import ast
import inspect
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import bsproxy
from bsproxy import _native

PACKAGE = Path(bsproxy.__file__).parent
SOURCE = Path(__file__).resolve().parents[1]
STUB = SOURCE / "python" / "bsproxy" / "_native.pyi"

Param = Tuple[str, str, Optional[str]]
"""(name, kind, default as source text)."""


def stub_params(fn: ast.FunctionDef) -> List[Param]:
    a = fn.args
    params: List[Param] = []
    positional = a.posonlyargs + a.args
    defaults = [None] * (len(positional) - len(a.defaults)) + list(a.defaults)
    for arg, default in zip(positional, defaults):
        kind = "POSITIONAL_ONLY" if arg in a.posonlyargs else "POSITIONAL_OR_KEYWORD"
        params.append((arg.arg, kind, None if default is None else ast.unparse(default)))
    for arg, default in zip(a.kwonlyargs, a.kw_defaults):
        params.append((arg.arg, "KEYWORD_ONLY", None if default is None else ast.unparse(default)))
    return [p for p in params if p[0] != "self"]


def runtime_params(obj: object) -> List[Param]:
    sig = inspect.signature(obj)  # type: ignore[arg-type]
    out: List[Param] = []
    for p in sig.parameters.values():
        if p.name in ("self", "$self"):
            continue
        default = None if p.default is inspect.Parameter.empty else repr(p.default)
        out.append((p.name, p.kind.name, default))
    return out


def stub_tree() -> ast.Module:
    return ast.parse(STUB.read_text())


def is_property(fn: ast.FunctionDef) -> bool:
    return any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list)


def test_the_installed_package_carries_the_stub_and_marker() -> None:
    assert (PACKAGE / "py.typed").exists()
    assert (PACKAGE / "_native.pyi").read_text() == STUB.read_text()


def test_every_name_of_the_module_is_in_the_stub_and_the_other_way() -> None:
    tree = stub_tree()
    stubbed = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            stubbed.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            stubbed.add(node.target.id)
    runtime = {n for n in dir(_native) if not n.startswith("__")}
    helpers = {"_T", "Bus", "Data"}
    assert runtime == stubbed, (runtime - stubbed, stubbed - runtime)
    assert not (helpers & runtime)


def test_every_signature_matches() -> None:
    checked = 0
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            assert stub_params(node) == runtime_params(getattr(_native, node.name)), node.name
            checked += 1
        if not isinstance(node, ast.ClassDef):
            continue
        cls = getattr(_native, node.name)
        methods: Dict[str, ast.FunctionDef] = {
            f.name: f for f in node.body if isinstance(f, ast.FunctionDef)
        }
        runtime = {
            n for n in vars(cls) if not (n.startswith("__") and n.endswith("__"))
        }
        stubbed = {n for n in methods if not (n.startswith("__") and n.endswith("__"))}
        assert runtime == stubbed, (node.name, runtime - stubbed, stubbed - runtime)
        for name, fn in methods.items():
            if name.startswith("__") and name.endswith("__"):
                assert hasattr(cls, name), (node.name, name)
                continue
            attr = inspect.getattr_static(cls, name)
            if is_property(fn):
                assert inspect.isgetsetdescriptor(attr) or isinstance(attr, property), (node.name, name)
            else:
                assert callable(attr), (node.name, name)
                assert stub_params(fn) == runtime_params(getattr(cls, name)), (node.name, name)
            checked += 1
    assert checked > 100


def test_every_public_name_has_a_docstring() -> None:
    for name in bsproxy.__all__:
        thing = getattr(bsproxy, name)
        if callable(thing):
            assert (thing.__doc__ or "").strip(), name
        if isinstance(thing, type):
            for attr, value in vars(thing).items():
                if attr.startswith("_"):
                    continue
                assert (getattr(value, "__doc__", None) or "").strip(), f"{name}.{attr}"
    from bsproxy import aio

    for name in aio.__all__:
        thing = getattr(aio, name)
        assert (thing.__doc__ or "").strip(), name
        if isinstance(thing, type):
            for attr, value in vars(thing).items():
                if not attr.startswith("_"):
                    assert (getattr(value, "__doc__", None) or "").strip(), f"aio.{name}.{attr}"


def test_mypy_strict_passes_on_the_examples_and_the_package() -> None:
    for target in ([str(SOURCE / "examples")], ["-p", "bsproxy"]):
        run = subprocess.run(
            [sys.executable, "-m", "mypy", "--strict", "--no-incremental", *target],
            capture_output=True,
            text=True,
            cwd=SOURCE,
            timeout=600,
        )
        assert run.returncode == 0, run.stdout + run.stderr
