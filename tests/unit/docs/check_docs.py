#!/usr/bin/env python3
"""The wire contract lives in the repository, and what cites it points at it.

Fails when a tracked file of the repository other than this script refers to the contract's
old home outside the repository, or when a citation such as "docs/protocol.md section 3" names
a section that docs/protocol.md does not have, or does not name the file at all ("protocol
section 3"). Sections are the "## N. Title" headings of
docs/protocol.md, which must be numbered 1, 2, 3, ... in order: code cites them by number.

Usage: check_docs.py [REPOSITORY_ROOT]  (default: two folders above this script)
"""

import pathlib
import re
import subprocess
import sys

SELF = pathlib.Path(__file__).resolve()
CONTRACT = pathlib.Path("docs/protocol.md")

# Where the contract used to be: beside the checkout, so a clone alone could not read it.
OUTSIDE = re.compile(r"\.\./shared|shared/design")
# Between the words of a citation: spaces, a line break, and the comment leader of the next
# line when a comment wraps ("protocol.md\n// section 4").
GAP = r"(?:\s|//|#|\*)+"
CITATION = re.compile(
    r"(?P<file>(?:docs/)?protocol(?:\.md)?)" + GAP + r"sections?" + GAP +
    r"(?P<numbers>\d+(?:(?:\s*,\s*|\s+and\s+|\s+or\s+)\d+)*)",
    re.IGNORECASE)
NUMBER = re.compile(r"\d+")
HEADING = re.compile(r"^## (\d+)\. ", re.MULTILINE)


def repository_files(root):
    """The files git tracks; without git (a source tarball), a walk of the tree."""
    try:
        listing = subprocess.run(
            ["git", "-C", str(root), "ls-files", "-z"],
            check=True, capture_output=True).stdout
        names = [name for name in listing.decode("utf-8", "replace").split("\0") if name]
        return [root / name for name in sorted(set(names))]
    except (OSError, subprocess.CalledProcessError):
        # A source tree that is no git checkout: skip build outputs and hidden folders.
        skipped = ("build", "out", ".")
        return sorted(path for path in root.rglob("*")
                      if path.is_file() and
                      not path.relative_to(root).parts[0].startswith(skipped))


def contract_sections(root, faults):
    path = root / CONTRACT
    if not path.is_file():
        faults.append(f"{CONTRACT}: missing; it is the wire contract that code cites")
        return set()
    numbers = [int(n) for n in HEADING.findall(path.read_text(encoding="utf-8"))]
    if numbers != list(range(1, len(numbers) + 1)):
        faults.append(f"{CONTRACT}: sections are numbered {numbers}, not 1, 2, 3, ... in order")
    return set(numbers)


def check(root):
    faults = []
    sections = contract_sections(root, faults)
    for path in repository_files(root):
        if path.resolve() == SELF or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue  # binary
        text = data.decode("utf-8", "replace")
        name = path.relative_to(root)

        def line_of(offset):
            return text.count("\n", 0, offset) + 1

        for match in OUTSIDE.finditer(text):
            faults.append(f"{name}:{line_of(match.start())}: refers to '{match.group(0)}', "
                          f"outside the repository; the contract is {CONTRACT}")
        for match in CITATION.finditer(text):
            cited = " ".join(match.group(0).split())
            if not match.group("file").lower().endswith(".md"):
                faults.append(f"{name}:{line_of(match.start())}: '{cited}' does not name the "
                              f"file; write '{CONTRACT} section N'")
            for number in NUMBER.findall(match.group("numbers")):
                if int(number) not in sections:
                    faults.append(f"{name}:{line_of(match.start())}: '{cited}' cites section "
                                  f"{number}, which {CONTRACT} does not have "
                                  f"(it has {sorted(sections)})")
    return faults


def main():
    root = pathlib.Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else SELF.parents[3]
    faults = check(root)
    for fault in faults:
        print(fault)
    if faults:
        print(f"check_docs: {len(faults)} fault(s)")
        return 1
    print("check_docs: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
