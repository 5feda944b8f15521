#!/usr/bin/env python3
"""The terrain benchmark's two README tables, settings chosen on validation.

For continuous heights (the headline) and for the paper's quantised ones,
every planning setting of the grid below (`--symmetrise` x `--prune`) is
scored on the validation test sets (`hexnav eval --seed 1`); the one with
the best mean %Opt over the sizes is chosen, and only it is scored on the
test sets (`--seed 0`), which no choice ever looks at. The tables go into
the README's `terrain-continuous` and `terrain-quantised` blocks
(scripts/readme_tables.py).

Usage: scripts/terrain_tables.py [--hexnav PATH] [--weights FILE] [--n N] [--readme FILE]
Takes about 5 minutes on 2 cores with the default 1000 maps per size.
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parent.parent
SIZES = "8,15,28,45"
GRID = [(s, p) for s in ("off", "all") for p in ("0.02", "0.5")]
PAPER = {8: "95.2 / 96.5", 15: "93.7 / 94.3", 28: "89.6 / 89.9", 45: "85.3 / 87.6"}


def evaluate(hexnav, weights, continuous, seed, n, symmetrise, prune):
    args = [hexnav, "eval", "--env", "terrain", "--sizes", SIZES, "--n", str(n),
            "--seed", str(seed), "--symmetrise", symmetrise, "--prune", prune, "--json", "-q"]
    if continuous:
        args.append("--continuous")
    if weights:
        args += ["--weights", weights]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def table(hexnav, weights, continuous, n):
    kind = "continuous" if continuous else "quantised"
    scores = {}
    for s, p in GRID:
        rows = evaluate(hexnav, weights, continuous, 1, n, s, p)
        scores[(s, p)] = sum(r["pct_opt"] for r in rows) / len(rows)
        print(f"{kind} validation --symmetrise {s} --prune {p}: mean %Opt {scores[(s, p)]:.2f}",
              file=sys.stderr)
    s, p = max(GRID, key=lambda k: scores[k])
    test = evaluate(hexnav, weights, continuous, 0, n, s, p)
    flag = " --continuous" if continuous else ""
    lines = [
        f"`hexnav eval --env terrain{flag} --symmetrise {s} --prune {p} --seed 0` "
        f"(chosen on the validation sets, `--seed 1`: mean %Opt "
        + ", ".join(f"{a} {b} {scores[(a, b)]:.2f}" for a, b in GRID) + "):",
        "",
        "| m | maps | %Opt / %Suc | plan ms (median) | paper's CIN |",
        "|---|---|---|---|---|",
    ]
    for r in test:
        lines.append(f"| {r['size']} | {r['n']} | {r['pct_opt']:.2f} / {r['pct_suc']:.2f} | "
                     f"{r['plan_ms_median']:.2f} | {PAPER.get(r['size'], '—')} |")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hexnav", default=str(REPO / "target/release/hexnav"))
    parser.add_argument("--weights", default=None, help="terrain weights (default: the bundled)")
    parser.add_argument("--n", type=int, default=1000, help="maps per size")
    parser.add_argument("--readme", default=str(REPO / "README.md"))
    args = parser.parse_args()
    blocks = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, continuous in (("terrain-continuous", True), ("terrain-quantised", False)):
            path = pathlib.Path(tmp) / f"{name}.md"
            path.write_text(table(args.hexnav, args.weights, continuous, args.n))
            print(path.read_text())
            blocks.append(f"{name}={path}")
        subprocess.run(
            [sys.executable, str(REPO / "scripts/readme_tables.py"), *blocks, "--readme", args.readme],
            check=True,
        )


if __name__ == "__main__":
    main()
