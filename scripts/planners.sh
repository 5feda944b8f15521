#!/usr/bin/env bash
# The planners' table: every planner of the comparison run on the same
# worlds and seeds of one split, then set side by side
# (`hexnav bench-nav --compare`) into OUT/compare.md.
#
#   cin      today's default stack: the bundled capability module, value
#            iteration and every default rule (`planner.kind: cin`)
#   rule     exact |dh| <= climb-limit kernels on the perceived map, no
#            module, the same rules around them (`planner.kind: rule`)
#   costmap  a Nav2-style classical planner: elevation_mapping-style
#            traversability filters and Dijkstra (`planner.kind: costmap`)
#   walks    with WALKS_WEIGHTS set: CIN with the module learned from the
#            robot's exploration walks (`hexnav explore`, `hexnav train
#            --from-bags`) in those weights, `enforce_climb_limits` off so
#            that the module decides
#
# Usage: scripts/planners.sh [OUT]   (default: bench-nav-planners)
# Environment: SPLIT (default held-out), COUNT seeds per family (default
# 8), SKIP seeds of the split first (default 0), JOBS (default: the
# machine's cores), REAL_TERRAIN (default ../shared/data beside the
# repository; the real-terrain worlds are left out when it is missing),
# HEXNAV (default: the release build, built first).
# Takes about COUNT x 7 minutes on 2 cores per planner.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
out="${1:-bench-nav-planners}"
split="${SPLIT:-held-out}"
count="${COUNT:-8}"
skip="${SKIP:-0}"
real_terrain="${REAL_TERRAIN:-$repo/../shared/data}"
if [[ -z "${HEXNAV:-}" ]]; then
    cargo build --release --locked --quiet
    HEXNAV="$repo/target/release/hexnav"
fi
jobs=()
[[ -n "${JOBS:-}" ]] && jobs=(--jobs "$JOBS")
real=()
if [[ -d "$real_terrain" ]]; then
    real=(--real-terrain "$real_terrain")
else
    echo "note: $real_terrain missing: no real-terrain worlds" >&2
fi

compare=()
suite() {
    local name="$1"
    shift
    echo "== $name: $split, $count seeds per family from $skip" >&2
    "$HEXNAV" bench-nav -q --split "$split" --count "$count" --skip "$skip" \
        "${real[@]}" "${jobs[@]}" --out "$out/$name" "$@"
    compare+=("$name=$out/$name")
}
if [[ -n "${WALKS_WEIGHTS:-}" ]]; then
    suite walks -p "planner.weights:=$WALKS_WEIGHTS" -p planner.enforce_climb_limits:=false
fi
for kind in rule costmap cin; do
    suite "$kind" -p "planner.kind:=$kind"
done
"$HEXNAV" bench-nav --out "$out" --compare "${compare[@]}"
