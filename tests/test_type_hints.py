"""Every public function of ``airsurv_opt`` is fully annotated.

Public: a module-level function, or a method of a module-level class, whose name (and, for a
method, whose class's name) does not start with ``_``.  Fully annotated: every parameter but
``self``/``cls`` (``*args`` and ``**kwargs`` included) has an annotation, and so does the return.
The source is parsed (``ast``), not imported, so heavy or optional imports do not matter.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "airsurv_opt"

Function = ast.FunctionDef | ast.AsyncFunctionDef


def public_functions(tree: ast.Module) -> Iterator[tuple[str, Function]]:
    """(qualified name, node) of the module's public functions and its public classes' public methods."""
    for node in tree.body:
        if isinstance(node, Function) and not node.name.startswith("_"):
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for item in node.body:
                if isinstance(item, Function) and not item.name.startswith("_"):
                    yield f"{node.name}.{item.name}", item


def missing_annotations(fn: Function) -> list[str]:
    """Names of the unannotated parameters (``*args``/``**kwargs`` with their stars), then ``return``."""
    args = fn.args
    named = [a for a in args.posonlyargs + args.args + args.kwonlyargs if a.arg not in ("self", "cls")]
    missing = [a.arg for a in named if a.annotation is None]
    if args.vararg is not None and args.vararg.annotation is None:
        missing.append(f"*{args.vararg.arg}")
    if args.kwarg is not None and args.kwarg.annotation is None:
        missing.append(f"**{args.kwarg.arg}")
    if fn.returns is None:
        missing.append("return")
    return missing


def unannotated() -> list[str]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for name, fn in public_functions(tree):
            missing = missing_annotations(fn)
            if missing:
                where = path.relative_to(PACKAGE.parent)
                out.append(f"{where}:{fn.lineno} {name}: {', '.join(missing)}")
    return out


def test_the_scan_sees_functions_and_methods():
    found = {name for p in PACKAGE.rglob("*.py") for name, _ in public_functions(ast.parse(p.read_text()))}
    assert {"solve_exact", "I.sqr", "MinDistanceModel.objective", "OPModel.gsec_row"} <= found


def test_missing_annotations_names_what_is_missing():
    fn = ast.parse("def f(self, a, b: int, *args, c, **kw): ...").body[0]
    assert missing_annotations(fn) == ["a", "c", "*args", "**kw", "return"]
    full = ast.parse("def g(a: int, *args: str, **kw: float) -> None: ...").body[0]
    assert missing_annotations(full) == []


def test_every_public_function_is_annotated():
    missing = unannotated()
    assert not missing, f"{len(missing)} public function(s) without full annotations:\n" + "\n".join(missing)
