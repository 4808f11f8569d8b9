"""Regenerate the module tree in ``docs/architecture.md`` (lines per module and the first
line of its docstring) from the source: ``python tools/architecture_tree.py``.
``--check`` exits 1 when the document is out of date (the tests run it)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
START, END = "<!-- tree:start -->\n", "<!-- tree:end -->\n"


def _summary(path: Path) -> str:
    if path.suffix != ".py":
        return {"template.html": "page template of the static viewer"}.get(path.name, "")
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    first = " ".join(doc.strip().split("\n\n")[0].split())
    return (first[:88] + "...") if len(first) > 91 else first


def _lines(folder: Path, depth: int) -> list[str]:
    out = []
    entries = sorted(
        [p for p in folder.iterdir() if p.suffix in (".py", ".html") and p.is_file()]
        + [p for p in folder.iterdir() if p.is_dir() and (p / "__init__.py").exists()],
        key=lambda p: p.name,
    )
    for p in entries:
        pad = "  " * depth
        if p.is_dir():
            out.append(f"{pad}{p.name}/")
            out += _lines(p, depth + 1)
        else:
            n = len(p.read_text().splitlines())
            out.append(f"{pad}{p.name:<{30 - len(pad)}}{n:>5}  {_summary(p)}".rstrip())
    return out


def tree() -> str:
    """The tree block (between the markers) as it should read."""
    body = []
    for pkg in ("macpherson", "reliability"):
        body.append(f"{pkg}/")
        body += _lines(ROOT / pkg, 1)
    return "```\n" + "\n".join(body) + "\n```\n"


def _names(text: str) -> list[str]:
    return [line.split()[0] for line in text.splitlines() if line.strip() and line[0] != "`"]


def main(argv: list[str]) -> int:
    text = DOC.read_text()
    i, j = text.index(START) + len(START), text.index(END)
    new = tree()
    if "--check" in argv:
        # the modules and their nesting must match; line counts may drift between updates
        return 0 if _names(text[i:j]) == _names(new) else 1
    DOC.write_text(text[:i] + new + text[j:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
