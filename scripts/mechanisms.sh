#!/usr/bin/env bash
# The body's mechanisms: the physics robot's legs reach past its cell, and
# four mechanisms around the plan answer that (and a slope limit beside
# them). Each is switched on alone
# over a baseline with all four off, then all four together, on the same
# worlds and seeds of one split, set side by side (`hexnav bench-nav
# --compare`) into OUT/compare.md. They are measured on the train split
# and chosen on validation (SPLIT=validation); held-out figures come from
# scripts/planners.sh once the default is set.
#
#   inflation_0_4     planner.inflation_m 0.4 instead of 0.28 (the middle
#                     legs stand 0.42 m out from the body's centre)
#   foot_reach        gaits.foot_reach_m 0.45: a move lifts for the steps
#                     within the feet's reach ahead and behind
#   cell_hysteresis   planner.cell_hysteresis_m 0.06: the start cell held
#                     while the base sways across a border
#   inflate_drops     planner.inflate_drops: ditches' edges inflated too
#   max_slope_25      planner.max_slope_deg 25: cells steeper than the
#                     physics robot's measured slope limit closed
#   three             the first three together
#   all               the four together
#
# Usage: scripts/mechanisms.sh [OUT] [NAME...]   (default OUT
# bench-nav-mechanisms, every one above)
# Environment: SPLIT (default train), COUNT seeds per family (default 3),
# SKIP, JOBS, HEXNAV_REAL_TERRAIN, HEXNAV, README_BLOCK as for
# scripts/planners.sh. A suite already in OUT with the same settings is
# kept. About COUNT x 3 minutes a suite on 2 cores.
set -euo pipefail

out="$(realpath -m "${1:-bench-nav-mechanisms}")"
shift || true
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"

baseline=(-p planner.inflation_m:=0.28 -p gaits.foot_reach_m:=0
    -p planner.cell_hysteresis_m:=0 -p planner.inflate_drops:=false
    -p planner.max_slope_deg:=0)
declare -A on=(
    [inflation_0_4]="planner.inflation_m:=0.4"
    [foot_reach]="gaits.foot_reach_m:=0.45"
    [cell_hysteresis]="planner.cell_hysteresis_m:=0.06"
    [inflate_drops]="planner.inflate_drops:=true"
    [max_slope_25]="planner.max_slope_deg:=25"
)
order=(inflation_0_4 foot_reach cell_hysteresis inflate_drops max_slope_25 three all)
declare -A together=(
    [three]="inflation_0_4 foot_reach cell_hysteresis"
    [all]="inflation_0_4 foot_reach cell_hysteresis inflate_drops"
)
if (($# > 0)); then
    order=("$@")
fi
for name in "${order[@]}"; do
    if [[ -z "${together[$name]:-}" && -z "${on[$name]:-}" ]]; then
        echo "unknown mechanism '$name' (one of: ${!on[*]} ${!together[*]})" >&2
        exit 2
    fi
done

# shellcheck source=scripts/suites.sh
source "$repo/scripts/suites.sh"
suites_init "$out" "${SPLIT:-train}" "${COUNT:-3}" "${SKIP:-0}" "mechanisms"
suite baseline "${baseline[@]}"
for name in "${order[@]}"; do
    if [[ -n "${together[$name]:-}" ]]; then
        every=()
        for m in ${together[$name]}; do
            every+=(-p "${on[$m]}")
        done
        suite "$name" "${baseline[@]}" "${every[@]}"
    else
        suite "$name" "${baseline[@]}" -p "${on[$name]}"
    fi
done
compare_suites
