#!/usr/bin/env bash
# The rules' ablation: today's default stack, then each of its rules
# switched off alone, on the same worlds and seeds of one split, set side
# by side (`hexnav bench-nav --compare`) into OUT/compare.md. A rule stays
# in the default only if it helps on the train split (the default here);
# a second run on held-out (SPLIT=held-out) checks that no kept rule hurts
# there, and nothing is chosen on it.
#
# Usage: scripts/ablation.sh [OUT] [RULE...]   (default OUT
# bench-nav-ablation, every rule below)
# Environment: SPLIT (default train), COUNT seeds per family (default 2),
# SKIP, JOBS, HEXNAV_REAL_TERRAIN, HEXNAV, README_BLOCK as for
# scripts/planners.sh;
# PLANNER (planner.kind, default cin). A suite already in OUT with the same
# settings is kept.
#
# `stall_blame` switches off the progress checker itself
# (`planner.stall_timeout_s` 0), and with it every rule that acts on a
# stall (refused and distrusted cells, ledge guesses, forgetting).
set -euo pipefail

out="$(realpath -m "${1:-bench-nav-ablation}")"
shift || true
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"

# Each rule and the override that switches it off.
declare -A off=(
    [enforce_climb_limits]="planner.enforce_climb_limits:=false"
    [allow_unknown]="planner.allow_unknown:=false"
    [refuse_unknown_after_stall]="planner.refuse_unknown_after_stall:=false"
    [distrust_after_stalls]="planner.distrust_after_stalls:=0"
    [drop_estimate]="planner.drop_estimate_m:=0"
    [forget_stalls_on_no_path]="planner.forget_stalls_on_no_path:=false"
    [inflation]="planner.inflation_m:=0"
    [reset_start_ground]="planner.reset_start_ground:=false"
    [ground_from_odom]="grid.ground_from_odom:=false"
    [unknown_reads_level]="planner.unknown_reads_level:=false"
    [stall_blame]="planner.stall_timeout_s:=0"
)
order=(enforce_climb_limits allow_unknown refuse_unknown_after_stall
    distrust_after_stalls drop_estimate forget_stalls_on_no_path inflation
    reset_start_ground ground_from_odom unknown_reads_level stall_blame)
if (($# > 0)); then
    order=("$@")
fi
for rule in "${order[@]}"; do
    if [[ -z "${off[$rule]:-}" ]]; then
        echo "unknown rule '$rule' (one of: ${!off[*]})" >&2
        exit 2
    fi
done

# shellcheck source=scripts/suites.sh
source "$repo/scripts/suites.sh"
planner="${PLANNER:-cin}"
suites_init "$out" "${SPLIT:-train}" "${COUNT:-2}" "${SKIP:-0}" "planner.kind $planner"
suite default -p "planner.kind:=$planner"
for rule in "${order[@]}"; do
    suite "no_$rule" -p "planner.kind:=$planner" -p "${off[$rule]}"
done
compare_suites
