#!/usr/bin/env bash
# The rules' ablation: today's default stack, then each of its rules
# switched off alone, on the same worlds and seeds of one split, set side
# by side (`hexnav bench-nav --compare`) into OUT/compare.md. Run it on the
# train split to decide, then on held-out to confirm a rule does no harm
# there.
#
# Usage: scripts/ablation.sh [OUT] [RULE...]   (default OUT bench-nav-ablation,
# every rule below)
# Environment: SPLIT (default train), COUNT seeds per family (default 2),
# SKIP, JOBS, REAL_TERRAIN, PLANNER (planner.kind, default cin), HEXNAV, as
# for scripts/planners.sh. A suite already in OUT (its runs.json) is kept,
# so an interrupted ablation goes on where it stopped.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
out="${1:-bench-nav-ablation}"
shift || true
split="${SPLIT:-train}"
count="${COUNT:-2}"
skip="${SKIP:-0}"
planner="${PLANNER:-cin}"
real_terrain="${REAL_TERRAIN:-$repo/../shared/data}"
if [[ -z "${HEXNAV:-}" ]]; then
    cargo build --release --locked --quiet
    HEXNAV="$repo/target/release/hexnav"
fi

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
    [[ -n "${off[$rule]:-}" ]] || { echo "unknown rule '$rule' (one of: ${!off[*]})" >&2; exit 2; }
done

jobs=()
[[ -n "${JOBS:-}" ]] && jobs=(--jobs "$JOBS")
real=()
[[ -d "$real_terrain" ]] && real=(--real-terrain "$real_terrain")
suite() {
    local name="$1"
    shift
    if [[ -f "$out/$name/runs.json" ]]; then
        echo "== $name: kept from an earlier run" >&2
        return
    fi
    echo "== $name" >&2
    "$HEXNAV" bench-nav -q --split "$split" --count "$count" --skip "$skip" \
        "${real[@]}" "${jobs[@]}" --out "$out/$name" -p "planner.kind:=$planner" "$@"
}
suite default
compare=("default=$out/default")
for rule in "${order[@]}"; do
    suite "no_$rule" -p "${off[$rule]}"
    compare+=("no_$rule=$out/no_$rule")
done
"$HEXNAV" bench-nav --out "$out" --compare "${compare[@]}"
