"""The layers run one way: envs <- options <- managers <- episode runner <- training and library <- CLI.

Every import statement of every project module (function-level ones included) is parsed, and none may name a
module of a higher layer. `envs/` imports nothing of `options/` or `hrl/`, and `options/` nothing of `hrl/`.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: hrl's own utilities, with no project imports above envs: any layer of hrl may use them (envs and options may not).
UTILITIES = ("hrl.errors", "hrl.atomic", "hrl.progress", "hrl.seeds", "hrl.dataclass_io", "hrl.runlock",
             "hrl.torch_io", "hrl.assets", "hrl.provenance", "hrl.parallel")
#: (module prefix, layer), most specific first.
LAYERS: tuple[tuple[str, int], ...] = (
    ("envs", 0),
    ("options", 1),
    ("hrl.managers", 2),
    ("hrl.episode", 3), ("hrl.perturb", 3), ("hrl.metrics", 3), ("hrl.mcaplog", 3), ("hrl.camera", 3),
    ("hrl.datasets", 3),
    ("hrl.train", 4), ("hrl.sac", 4), ("hrl.recipes", 4), ("hrl.defaults", 4), ("hrl.stack", 4),
    ("hrl.reproduce", 4), ("hrl.bench", 4), ("hrl.api", 4),
    ("hrl.commands", 5), ("hrl.cli", 5), ("hrl", 4),
)


def layer(module: str) -> int | None:
    """The layer of a project module, -1 for hrl's utilities, None for a module outside the project."""
    if any(module == u or module.startswith(u + ".") for u in UTILITIES):
        return -1
    for prefix, n in LAYERS:
        if module == prefix or module.startswith(prefix + "."):
            return n
    return None


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported module) for every import in the file; relative imports resolved."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            out += [(node.lineno, f"{base}.{a.name}" if layer(f"{base}.{a.name}") is not None
                     and (ROOT / Path(*f"{base}.{a.name}".split("."))).with_suffix(".py").exists() else base)
                    for a in node.names]
    return out


def project_files() -> list[Path]:
    return sorted(p for d in ("envs", "options", "hrl") for p in (ROOT / d).rglob("*.py"))


def upward_imports() -> list[str]:
    bad = []
    for path in project_files():
        me = module_name(path)
        mine = layer(me)
        for line, target in imports(path):
            theirs = layer(target)
            if theirs is None or mine is None:
                continue
            if mine in (0, 1) and target.split(".")[0] == "hrl":
                bad.append(f"{me}:{line} imports {target} (envs and options import nothing of hrl)")
            elif mine in (0, 1) and mine < theirs:
                bad.append(f"{me}:{line} imports {target} (layer {theirs} above {mine})")
            elif mine >= 0 and theirs > mine:
                bad.append(f"{me}:{line} imports {target} (layer {theirs} above {mine})")
            elif mine == -1 and theirs not in (-1, 0):
                bad.append(f"{me}:{line}: the utility imports {target}")
    return bad


def test_no_import_runs_up_the_layers():
    bad = upward_imports()
    assert not bad, "imports that run up the layers:\n" + "\n".join(bad)


def test_the_checker_sees_an_upward_import(tmp_path, monkeypatch):
    """The checker itself: an envs module that imports hrl, or a manager that imports the episode runner, is caught
    (written to a scratch copy of the tree's layout, so no project file changes)."""
    fake = tmp_path / "envs"
    fake.mkdir()
    (fake / "bad.py").write_text("def f():\n    from hrl.errors import UserError\n")
    (tmp_path / "hrl" / "managers").mkdir(parents=True)
    (tmp_path / "hrl" / "managers" / "bad.py").write_text("from hrl.episode import run_episode\n")
    (tmp_path / "options").mkdir()
    monkeypatch.setattr(__import__(__name__), "ROOT", tmp_path)
    bad = upward_imports()
    assert any("envs.bad:2 imports hrl.errors" in b for b in bad)
    assert any("hrl.managers.bad:1 imports hrl.episode" in b for b in bad)
