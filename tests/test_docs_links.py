"""Every relative link in README.md and docs/*.md resolves: the file (or
folder) exists, and a `#fragment` names a heading of the Markdown file it
points into (GitHub's heading anchors). A file that a command of the
project writes (docs/results.md, by `tracked-fmus study`) may be linked
before it has been written."""

import argparse
import re
import unicodedata

import pytest

from conftest import ROOT

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: [text](target) and [text](target "title"), not images' data or autolinks
LINK = re.compile(r"(?<!\\)\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~)")


def generated_files():
    """Files the project's commands write, which a link may point to before
    they exist: the default output of `tracked-fmus study`."""
    from tracked_fmus.jobs import study

    p = argparse.ArgumentParser()
    study.add_arguments(p)
    return {(ROOT / p.get_default("out")).resolve()}


def prose_lines(text):
    """The lines outside fenced code blocks, with inline code removed."""
    fenced = False
    for line in text.splitlines():
        if FENCE.match(line.strip()):
            fenced = not fenced
            continue
        if not fenced:
            yield re.sub(r"`[^`]*`", "", line)


def links(path):
    for line in prose_lines(path.read_text()):
        for target in LINK.findall(line):
            if not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, mailto:, ...
                yield target


def slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces
    to hyphens."""
    text = re.sub(r"`([^`]*)`", r"\1", heading.strip()).lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def anchors(path):
    seen, out = {}, set()
    for line in prose_lines(path.read_text()):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def test_the_documents_are_there():
    assert (ROOT / "README.md").is_file()
    assert len(DOCS) > 1


@pytest.mark.parametrize("doc", DOCS, ids=[str(d.relative_to(ROOT)) for d in DOCS])
def test_relative_links_resolve(doc):
    generated = generated_files()
    broken = []
    for target in links(doc):
        file_part, _, fragment = target.partition("#")
        dest = (doc.parent / file_part).resolve() if file_part else doc.resolve()
        if not dest.exists():
            if dest not in generated:
                broken.append(f"{target}: no such file")
            continue
        if fragment and dest.suffix == ".md" and fragment not in anchors(dest):
            broken.append(f"{target}: no heading #{fragment} in {dest.relative_to(ROOT)}")
    assert not broken, f"{doc.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_slug_is_githubs():
    assert slug("The wiring") == "the-wiring"
    assert slug("A loop to copy") == "a-loop-to-copy"
    assert slug("§12 Ground the loop is not told: the estimator learns mu_t") == (
        "12-ground-the-loop-is-not-told-the-estimator-learns-mu_t")
    assert slug("Use in `libcosim` / OMSimulator") == "use-in-libcosim--omsimulator"
