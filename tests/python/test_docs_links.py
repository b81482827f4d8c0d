"""The documentation is self-contained: every Markdown link and every `*.md` reference in the
repository resolves, anchors included, and nothing points at documents outside it.

- In Markdown files, links and images `[text](target)` (and reference definitions
  `[x]: target`) outside code resolve relative to the file, as GitHub renders them; a
  `#anchor` must be a heading of the target file (GitHub's slug) or an explicit `id`/`name`.
- Everywhere (Markdown, `.rs`, `.py`, `.pyi`, `.sh`, `.toml`), a bare mention of a Markdown
  file, such as `docs/physics.md#misprints` in a comment, resolves relative to the repository
  root or to the mentioning file's directory, with its anchor.
- No file mentions the handbook files the project was started from, which users never see.

Needs only the standard library (it does not import slidercrank).
"""

import os
import re
import subprocess
import unicodedata
from functools import lru_cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: Suffixes whose bare `*.md` mentions are checked.
CHECKED = (".md", ".rs", ".py", ".pyi", ".sh", ".toml")
#: Directories never looked into when git is not available.
SKIP_DIRS = {"target", ".git", ".venv", "node_modules", "__pycache__", "dist"}
#: Documents outside the repository that must not be referred to (spelt in two parts so that
#: this file does not mention them itself).
FORBIDDEN = tuple(name + ".md" for name in ("PHYSICS", "EFFECTS"))

FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
INLINE_CODE = re.compile(r"(`+)(.+?)\1")
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REF_DEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$")
EXPLICIT_ANCHOR = re.compile(r"<a\s+(?:name|id)=\"([^\"]+)\"|\bid=\"([^\"]+)\"")
URL = re.compile(r"[a-zA-Z][a-zA-Z0-9+.-]*://\S+")
MENTION = re.compile(r"(?<![\w./-])([\w][\w./-]*\.md)(#[\w-]+)?(?![\w])")


def repo_files():
    """The repository's files: git's view when available (what a fresh clone has)."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=REPO, capture_output=True, check=True,
        ).stdout.decode()
        files = [REPO / p for p in out.split("\0") if p]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for root, dirs, names in os.walk(REPO):
            dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.startswith(".")]
            files += [Path(root) / n for n in names]
    return sorted(f for f in files if f.is_file())


FILES = repo_files()
TEXT_FILES = [f for f in FILES if f.suffix in CHECKED]
MARKDOWN = [f for f in FILES if f.suffix == ".md"]


def rel(path):
    return path.relative_to(REPO).as_posix()


def prose_lines(text):
    """(line number, line, in_code_block) for every line of a Markdown text."""
    fenced = False
    for n, line in enumerate(text.split("\n"), 1):
        if FENCE.match(line):
            fenced = not fenced
            yield n, line, True
            continue
        yield n, line, fenced


def slug(heading):
    """GitHub's anchor of a heading: its text (code spans unwrapped, links to their text,
    emphasis dropped) lowercased, punctuation other than `-` and `_` removed, spaces to `-`."""
    text = INLINE_CODE.sub(lambda m: m.group(2), heading)
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text)
    text = re.sub(r"(\*+|(?<!\w)_+|_+(?!\w))", "", text)
    out = []
    for ch in text.strip().lower():
        if ch == " ":
            out.append("-")
        elif ch in "-_" or unicodedata.category(ch)[0] in "LN":
            out.append(ch)
    return "".join(out)


@lru_cache(maxsize=None)
def anchors(path):
    """Every anchor a Markdown file defines (duplicate headings get -1, -2, ... as on GitHub)."""
    seen = {}
    found = set()
    for _, line, code in prose_lines(path.read_text(encoding="utf-8")):
        if code:
            continue
        m = HEADING.match(line)
        if m:
            base = slug(m.group(2))
            k = seen.get(base, 0)
            seen[base] = k + 1
            found.add(base if k == 0 else f"{base}-{k}")
        for a, b in EXPLICIT_ANCHOR.findall(line):
            found.add(a or b)
    return frozenset(found)


def check_target(path, anchor, where):
    """An error message, or None when `path` (absolute) exists and defines `anchor`."""
    if not path.exists():
        return f"{where}: {rel_or_abs(path)} does not exist"
    if anchor:
        if path.suffix != ".md":
            return None  # anchors into code files are line numbers etc.: not checked
        if anchor not in anchors(path):
            known = ", ".join(sorted(anchors(path)))
            return f"{where}: #{anchor} is not an anchor of {rel(path)} (it has: {known})"
    return None


def rel_or_abs(path):
    try:
        return rel(path.resolve())
    except ValueError:
        return str(path)


def link_errors(md):
    errors = []
    text = md.read_text(encoding="utf-8")
    for n, line, code in prose_lines(text):
        if code:
            continue
        line = INLINE_CODE.sub("", line)
        targets = [m.group(1) for m in LINK.finditer(line)]
        m = REF_DEF.match(line)
        if m:
            targets.append(m.group(1))
        for target in targets:
            if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):
                continue  # http:, https:, mailto:
            where = f"{rel(md)}:{n}: link ({target})"
            path, _, anchor = target.partition("#")
            dest = (md.parent / path) if path else md
            err = check_target(dest, anchor, where)
            if err:
                errors.append(err)
    return errors


def mention_errors(f):
    errors = []
    text = f.read_text(encoding="utf-8", errors="replace")
    for n, line in enumerate(text.split("\n"), 1):
        line = URL.sub("", line)
        for m in MENTION.finditer(line):
            name, anchor = m.group(1), (m.group(2) or "")[1:]
            if name in FORBIDDEN:
                continue  # reported by test_no_outside_documents
            candidates = [REPO / name, f.parent / name]
            dest = next((c for c in candidates if c.exists()), candidates[0])
            err = check_target(dest, anchor, f"{rel(f)}:{n}: mention {m.group(0)}")
            if err:
                errors.append(err)
    return errors


def test_the_files_are_found():
    names = {rel(f) for f in MARKDOWN}
    assert {"README.md", "docs/physics.md", "docs/formats.md"} <= names, sorted(names)


def test_slugs_follow_github():
    assert slug("`sc simulate`") == "sc-simulate"
    assert slug("Real data: EMPS") == "real-data-emps"
    assert slug("Identification accuracy (measured)") == "identification-accuracy-measured"
    assert slug("Input profiles (`--input SPEC`, iq in A)") == "input-profiles---input-spec-iq-in-a"
    assert slug("The `slidercrank` Python package") == "the-slidercrank-python-package"


@pytest.mark.parametrize("md", MARKDOWN, ids=rel)
def test_markdown_links_resolve(md):
    errors = link_errors(md)
    assert not errors, "\n".join(errors)


def test_md_mentions_resolve():
    errors = [e for f in TEXT_FILES for e in mention_errors(f)]
    assert not errors, "\n".join(errors)


def test_no_outside_documents():
    hits = []
    for f in FILES:
        try:
            text = f.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        for n, line in enumerate(text.split("\n"), 1):
            if any(name in line for name in FORBIDDEN):
                hits.append(f"{rel(f)}:{n}: {line.strip()}")
    assert not hits, "documents outside the repository are referred to:\n" + "\n".join(hits)


def test_the_readme_is_a_landing_page():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(readme.split("\n")) <= 200
    for command in ("bash scripts/setup-and-run.sh", "bash scripts/test-all.sh"):
        assert command in readme
