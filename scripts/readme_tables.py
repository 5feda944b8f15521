#!/usr/bin/env python3
"""Puts generated tables into the README between their markers.

Usage: scripts/readme_tables.py NAME=FILE [NAME=FILE ...] [--readme README.md]

Each NAME's block in the README, the lines between
`<!-- BEGIN NAME -->` and `<!-- END NAME -->`, is replaced by FILE's text;
a NAME without markers is an error, so no table goes astray.
"""

import argparse
import pathlib
import re
import sys


def replace_block(text: str, name: str, body: str) -> str:
    pattern = re.compile(
        r"(<!-- BEGIN %s -->\n).*?(<!-- END %s -->)" % (re.escape(name), re.escape(name)),
        re.S,
    )
    if not pattern.search(text):
        raise SystemExit(f"README has no <!-- BEGIN {name} --> ... <!-- END {name} --> block")
    body = body.rstrip("\n") + "\n"
    return pattern.sub(lambda m: m.group(1) + body + m.group(2), text, count=1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tables", nargs="+", metavar="NAME=FILE")
    parser.add_argument("--readme", default=str(pathlib.Path(__file__).parent.parent / "README.md"))
    args = parser.parse_args()
    readme = pathlib.Path(args.readme)
    text = readme.read_text()
    for item in args.tables:
        name, sep, file = item.partition("=")
        if not sep or not name or not file:
            raise SystemExit(f"{item}: expected NAME=FILE")
        text = replace_block(text, name, pathlib.Path(file).read_text())
    readme.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
