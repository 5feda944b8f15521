#!/usr/bin/env bash
# Regenerates the simulator scenario bags in bags/ (bags/sim_<world>): one
# short closed-loop run per world, recorded with the lidar clouds, so that
# tests/scenario_bags.rs can replay them. The simulator is deterministic:
# the same build gives byte-identical bags. The bags also hold what the
# Navigator published during the run, so a change to the Navigator, its
# default parameters or the simulator changes them (the replay tests always
# run the current Navigator over the recorded inputs).
#
# Usage: scripts/make-bags.sh [WORLD...]   (default: every world below)
# Runs from any working directory. real_map is skipped, with a note, when
# the lidar map ../shared/data/hdl_localization_map2.pcd (beside the
# repository; HEXNAV_REAL_MAP_PCD names another) is missing.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"

# The recording settings (bags/README.md lists them too).
seed=0
time_limit_s=8
# The stairs run is longer: the replay test needs it on the stairs with the
# flat before them seen.
stairs_time_limit_s=14
lidar_azimuth_step_deg=2.0
lidar_rate_hz=5
# The lidar map real_map is built from (HEXNAV_REAL_MAP_PCD overrides it).
real_map_pcd="${HEXNAV_REAL_MAP_PCD:-$repo/../shared/data/hdl_localization_map2.pcd}"

all_worlds=(stairs uneven u_turn narrow left_turn random real_map)
if [ "$#" -gt 0 ]; then
    worlds=("$@")
else
    worlds=("${all_worlds[@]}")
fi

cargo build --locked

for world in "${worlds[@]}"; do
    extra=()
    if [ "$world" = real_map ]; then
        if [ ! -f "$real_map_pcd" ]; then
            echo "make-bags: skipping real_map: $real_map_pcd is missing" >&2
            continue
        fi
        extra=(--map "$real_map_pcd")
    fi
    out="bags/sim_$world"
    echo "make-bags: $out" >&2
    # Exit 4 = the goal was not reached within the time limit: expected for
    # these short recordings, and the bag is complete.
    status=0
    cargo run --locked --quiet -- sim \
        --world "$world" \
        --seed "$seed" \
        --time-limit "$([ "$world" = stairs ] && echo "$stairs_time_limit_s" || echo "$time_limit_s")" \
        --lidar-azimuth-step-deg "$lidar_azimuth_step_deg" \
        --lidar-rate-hz "$lidar_rate_hz" \
        --out "$out" \
        --png none \
        --force \
        --json \
        "${extra[@]}" || status=$?
    if [ "$status" -ne 0 ] && [ "$status" -ne 4 ]; then
        echo "make-bags: hexnav sim --world $world failed (exit $status)" >&2
        exit "$status"
    fi
done

du -sh bags/sim_* >&2
du -sh bags >&2
