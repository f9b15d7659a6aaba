"""Every cross-reference in the docs resolves: links, anchors, section numbers and file paths.

What is checked, over the repository's markdown (README.md, CONTRIBUTING.md, docs/**/*.md, the
generated report pages and the report's template), the docstrings and comments of every .py
file and the YAML in config/:

- a markdown link `[text](target)` to a relative target names a file or folder that exists, and
  its `#anchor` is a heading of the target (GitHub's slug: lower-case, punctuation dropped,
  spaces to hyphens, `-1`, `-2` for repeats) or an explicit `<a id=...>` / `<a name=...>`;
- a written reference `docs/<name>.md#anchor` names an anchor of that file;
- `docs/<name>.md section N` (or `<name>.md section N`, `sections N, M`) names a numbered heading
  of that file, and inside a numbered doc (design.md, model.md) a bare `section N` names one of
  its own, and a numbered doc's sections follow each other without a gap;
- a repository path (`pliobot_sim/...`, `pliobot_control/...`, `pliobot_msgs_py/...`, `test/...`,
  `config/...`, `docs/...`, `scripts/...`) names a file or folder that exists, or a module
  written without its `.py` (`pliobot_sim/simulator.Simulator`).

`check_references(root)` returns the problems as `path:line: message` lines; the self-tests
below feed it a fabricated tree with one broken reference of each kind.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Folders that are not the project's text: virtual environments, caches, build output, runs.
SKIPPED_DIRS = frozenset({"out", "build", "dist", "__pycache__", "node_modules"})

# The report's template is rendered into docs/report/report.md: its links resolve from there.
TEMPLATES = {"pliobot_control/lab/report/narrative.md": "docs/report"}

PATH_ROOTS = (
    "pliobot_sim",
    "pliobot_control",
    "pliobot_msgs_py",
    "test",
    "config",
    "docs",
    "scripts",
)

_PATH = re.compile(rf"(?<![\w./-])((?:{'|'.join(PATH_ROOTS)})/[\w.*/-]*)")
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_EXPLICIT_ANCHOR = re.compile(r"<a\s+(?:id|name)\s*=\s*[\"']([^\"']+)[\"']", re.IGNORECASE)
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_NUMBERED = re.compile(r"^(\d+(?:\.\d+)*)\.?(?:\s|$)")
_MD_ANCHOR = re.compile(r"(?<![\w./-])((?:[\w-]+/)*[\w-]+\.md)#([\w-]+)")
_NUMBER = r"\d+(?:\.\d+)*"
_SECTION = re.compile(
    r"(?:(?<![\w/.-])((?:[\w-]+/)*[\w-]+\.md)(?:'s)?\s+)?\bsections?\s+"
    rf"({_NUMBER}(?:(?:,\s+|,?\s+and\s+|\s+or\s+)(?!{_NUMBER}\s+(?:mm|um|m|s|ms|deg)\b){_NUMBER})*)"
)
_LINK_TARGET = re.compile(r"(?<=\])\([^)\s]+(?:\s+\"[^\"]*\")?\)")  # checked as links
_FENCE = re.compile(r"^\s*(```|~~~)")
_CODE_SPAN = re.compile(r"`[^`\n]*`")


def slug(heading: str) -> str:
    """GitHub's anchor for a heading's text: markup and punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text stays
    text = re.sub(r"<[^>]+>", "", text)  # inline HTML goes
    return re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")


class Doc:
    """One markdown file's anchors and numbered sections."""

    def __init__(self, text: str):
        self.anchors: set[str] = set(_EXPLICIT_ANCHOR.findall(text))
        self.sections: set[str] = set()
        self.gaps: list[tuple[int, str]] = []  # (line, number) of a section after a gap
        seen: dict[str, int] = {}
        for line_number, line in enumerate(_prose_lines(text), 1):
            match = _HEADING.match(line)
            if not match:
                continue
            title = match.group(2)
            base = slug(title)
            count = seen.get(base, 0)
            seen[base] = count + 1
            self.anchors.add(base if count == 0 else f"{base}-{count}")
            number = _NUMBERED.match(title)
            if number:
                parts = number.group(1).split(".")
                previous = ".".join(parts[:-1] + [str(int(parts[-1]) - 1)])
                if parts[-1] != "1" and previous not in self.sections:
                    self.gaps.append((line_number, number.group(1)))
                self.sections.add(number.group(1))

    @property
    def numbered(self) -> bool:
        return bool(self.sections)


def _prose_lines(text: str) -> list[str]:
    """The lines of a markdown text outside fenced code blocks (fenced lines become blank)."""
    lines, fenced = [], False
    for line in text.split("\n"):
        if _FENCE.match(line):
            fenced = not fenced
            lines.append("")
        else:
            lines.append("" if fenced else line)
    return lines


def _source_files(root: Path) -> list[Path]:
    files = []
    for path in sorted(root.rglob("*")):
        relative = path.relative_to(root)
        if any(
            part.startswith(".") or part in SKIPPED_DIRS or part.endswith(".egg-info")
            for part in relative.parts[:-1]
        ):
            continue
        if path.is_file() and path.suffix in (".md", ".py", ".yaml", ".yml"):
            files.append(path)
    return files


def _python_prose(source: str) -> list[tuple[int, str]]:
    """A .py file's docstrings and comments, each with the line it starts on."""
    chunks = []
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (
                body
                and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)
            ):
                chunks.append((body[0].lineno, body[0].value.value))
    run: list[str] = []
    start = last = 0
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type != tokenize.COMMENT:
            continue
        line = token.start[0]
        if run and line != last + 1:
            chunks.append((start, "\n".join(run)))
            run = []
        if not run:
            start = line
        run.append(token.string.lstrip("#"))
        last = line
    if run:
        chunks.append((start, "\n".join(run)))
    return chunks


class _Checker:
    def __init__(self, root: Path):
        self.root = root
        self.docs: dict[Path, Doc] = {}
        self.problems: list[str] = []

    def doc(self, path: Path) -> Doc:
        path = path.resolve()
        if path not in self.docs:
            self.docs[path] = Doc(path.read_text(encoding="utf-8"))
        return self.docs[path]

    def report(self, where: Path, line: int, message: str) -> None:
        self.problems.append(f"{where.relative_to(self.root).as_posix()}:{line}: {message}")

    def md_target(self, name: str, base: Path) -> Path | None:
        """The markdown file a written name (`docs/model.md`, `model.md`) means, if any."""
        for folder in (self.root, base, self.root / "docs"):
            candidate = folder / name
            if candidate.is_file():
                return candidate
        return None

    def path_exists(self, cited: str) -> bool:
        """A file or folder, a glob with a match, or a module written without `.py`
        (`pliobot_sim/simulator`, `pliobot_sim/simulator.Simulator`)."""
        if "*" in cited:
            return any(self.root.glob(cited))
        module = cited.rsplit("/", 1)
        module[-1] = module[-1].split(".", 1)[0]
        return (self.root / cited).exists() or (self.root / "/".join(module)).with_suffix(
            ".py"
        ).is_file()

    def check_file(self, path: Path) -> None:
        text = path.read_text(encoding="utf-8")
        relative = path.relative_to(self.root).as_posix()
        base = self.root / TEMPLATES.get(relative, path.parent.relative_to(self.root).as_posix())
        if path.suffix == ".md":
            prose = "\n".join(_prose_lines(text))
            self.check_links(path, _CODE_SPAN.sub(lambda m: " " * len(m.group()), prose), base)
            chunks = [(1, _LINK_TARGET.sub(lambda m: " " * len(m.group()), text))]
        elif path.suffix == ".py":
            chunks = _python_prose(text)
        else:
            chunks = [(1, text)]
        own = self.doc(path) if path.suffix == ".md" else None
        for line, number in own.gaps if own else ():
            self.report(path, line, f"section {number} follows a gap in the numbering")
        for first_line, chunk in chunks:
            self.check_prose(path, first_line, chunk, base, own)

    def check_links(self, path: Path, text: str, base: Path) -> None:
        for match in _LINK.finditer(text):
            target = match.group(1)
            line = text.count("\n", 0, match.start()) + 1
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):
                continue  # http:, mailto: ...
            name, _, anchor = target.partition("#")
            resolved = (base / name) if name else path
            if not resolved.exists():
                self.report(path, line, f"link to a missing file: {target}")
            elif anchor and resolved.suffix == ".md" and anchor not in self.doc(resolved).anchors:
                self.report(path, line, f"link to a missing anchor: {target}")

    def check_prose(
        self, path: Path, first_line: int, text: str, base: Path, own: Doc | None
    ) -> None:
        def line_of(match: re.Match) -> int:
            return first_line + text.count("\n", 0, match.start())

        for match in _PATH.finditer(text):
            cited = match.group(1).rstrip(".,;:-")
            if not self.path_exists(cited):
                self.report(path, line_of(match), f"missing path: {cited}")
        for match in _MD_ANCHOR.finditer(text):
            name, anchor = match.groups()
            target = self.md_target(name, base)
            if target is None:
                self.report(path, line_of(match), f"missing file: {name}")
            elif anchor not in self.doc(target).anchors:
                self.report(path, line_of(match), f"missing anchor: {name}#{anchor}")
        for match in _SECTION.finditer(text):
            name, numbers = match.groups()
            if name:
                target = self.md_target(name, base)
                if target is None:
                    self.report(path, line_of(match), f"missing file: {name}")
                    continue
                doc = self.doc(target)
            elif own is not None and own.numbered:
                doc, name = own, path.name
            else:
                continue  # "section N" of no named numbered doc
            for number in re.findall(_NUMBER, numbers):
                if number not in doc.sections:
                    self.report(path, line_of(match), f"{name} has no section {number}")


def check_references(root: Path) -> list[str]:
    """Every broken link, anchor, section reference and cited path under `root`."""
    checker = _Checker(root)
    for path in _source_files(root):
        checker.check_file(path)
    return checker.problems


def test_every_reference_in_the_repository_resolves():
    problems = check_references(ROOT)
    assert not problems, "broken references:\n" + "\n".join(problems)


def test_github_slugs():
    assert slug("4.1 Compliant legs (`sim.leg_compliance: piezo`, the default)") == (
        "41-compliant-legs-simleg_compliance-piezo-the-default"
    )
    assert slug("Leg transmission: crank arm lm = 0.4 mm") == "leg-transmission-crank-arm-lm--04-mm"
    assert slug("See [the model](model.md) here") == "see-the-model-here"


def _write(root: Path, relative: str, text: str) -> None:
    path = root / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def test_the_checker_reports_each_kind_of_broken_reference(tmp_path):
    _write(
        tmp_path,
        "docs/a.md",
        (
            "# A\n\n## 1. First\n\n## 2. Second\n\n### 2.1 Sub part\n\n## Plain (not numbered)\n\n"
            '<a id="custom"></a>\n\nAs section 2.1 says; as section 4 says.\n\n'
            "```\n# 9. not a heading\n```\n"
        ),
    )
    _write(tmp_path, "scripts/tool.py", '"""Calls scripts/tool.main and scripts/gone.main."""\n')
    _write(
        tmp_path,
        "pkg/mod.py",
        (
            '"""Uses docs/a.md section 2 and docs/a.md#custom; see test/nothing.py."""\n\n'
            "# config/none.yaml holds it (docs/a.md section 3)\n"
            'VALUE = "docs/unchecked.md"  # a string in code is not prose\n'
        ),
    )
    _write(tmp_path, "docs/gap.md", "# Gap\n\n## 1. One\n\n### 1.2 Two\n\n## 3. Three\n")
    _write(tmp_path, "config/x.yaml", "a: 1  # see docs/a.md#gone\n")
    _write(
        tmp_path,
        "README.md",
        (
            "[ok](docs/a.md#2-second) [ok](docs/a.md#plain-not-numbered) [ok](#readme)\n"
            "[missing file](docs/missing.md) [missing anchor](docs/a.md#nowhere)\n"
            "[no heading](docs/a.md#9-not-a-heading) [web](https://example.com/x)\n"
            "# README\n\n"
            "See docs/a.md section 1 and docs/a.md\nsections 2, 2.1 and 5; `pliobot_sim/gone.py`.\n"
            "`[not a link](nowhere.md)`\n"
        ),
    )
    problems = check_references(tmp_path)
    assert sorted(problems) == sorted(
        [
            "README.md:2: link to a missing file: docs/missing.md",
            "README.md:2: link to a missing anchor: docs/a.md#nowhere",
            "README.md:3: link to a missing anchor: docs/a.md#9-not-a-heading",
            "README.md:6: docs/a.md has no section 5",
            "README.md:7: missing path: pliobot_sim/gone.py",
            "config/x.yaml:1: missing anchor: docs/a.md#gone",
            "docs/a.md:13: a.md has no section 4",
            "docs/gap.md:5: section 1.2 follows a gap in the numbering",
            "docs/gap.md:7: section 3 follows a gap in the numbering",
            "pkg/mod.py:1: missing path: test/nothing.py",
            "pkg/mod.py:3: missing path: config/none.yaml",
            "pkg/mod.py:3: docs/a.md has no section 3",
            "scripts/tool.py:1: missing path: scripts/gone.main",
        ]
    )
