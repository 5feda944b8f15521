#!/usr/bin/env bash
# The planners' table: every planner of the comparison run on the same
# worlds and seeds of one split, then set side by side
# (`hexnav bench-nav --compare`) into OUT/compare.md.
#
#   walks    with WALKS_WEIGHTS set: CIN with the module learned from the
#            robot's exploration walks (`hexnav explore`, `hexnav train
#            --from-bags`) in those weights, `enforce_climb_limits` off so
#            that the module decides
#   rule     exact |dh| <= climb-limit kernels on the perceived map, no
#            module, the same rules around them (`planner.kind: rule`)
#   costmap  a Nav2-style classical planner: elevation_mapping-style
#            traversability filters and Dijkstra (`planner.kind: costmap`)
#   mechanisms  the default stack with the body's three mechanisms that
#            won on validation (scripts/mechanisms.sh's `three`: inflation
#            0.4 m, foot reach 0.45 m, cell hysteresis 0.06 m)
#   cin      today's default stack: the bundled capability module, value
#            iteration and every default rule (`planner.kind: cin`)
#
# Usage: scripts/planners.sh [OUT]   (default: bench-nav-planners)
# Environment: SPLIT (default held-out), COUNT seeds per family (default
# 8), SKIP seeds of the split first (default 0), JOBS (default: the
# machine's cores), HEXNAV_REAL_TERRAIN (default ../shared/data beside the
# repository; the real-terrain worlds are left out when it is missing),
# HEXNAV (default: the release build, built first), README_BLOCK (the
# README block the table goes into, e.g. planners-heldout; unset: none). A suite already in OUT
# with the same settings is kept, so an interrupted run goes on where it
# stopped. Takes about COUNT x 7 minutes on 2 cores per planner.
set -euo pipefail

out="$(realpath -m "${1:-bench-nav-planners}")"
weights="${WALKS_WEIGHTS:+$(realpath -m "$WALKS_WEIGHTS")}"
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
# shellcheck source=scripts/suites.sh
source "$repo/scripts/suites.sh"
suites_init "$out" "${SPLIT:-held-out}" "${COUNT:-8}" "${SKIP:-0}"

if [[ -n "$weights" ]]; then
    suite walks -p "planner.weights:=$weights" -p planner.enforce_climb_limits:=false
fi
for kind in rule costmap; do
    suite "$kind" -p "planner.kind:=$kind"
done
suite mechanisms -p planner.kind:=cin -p planner.inflation_m:=0.4 -p gaits.foot_reach_m:=0.45 \
    -p planner.cell_hysteresis_m:=0.06
suite cin -p planner.kind:=cin
compare_suites
