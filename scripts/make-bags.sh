#!/usr/bin/env bash
# Regenerates the simulator scenario bags in bags/ (bags/sim_<family>): one
# short closed-loop run per physics-world family, seed 0, recorded with the
# lidar clouds, so that tests/scenario_bags.rs can replay them. The
# simulator is deterministic: the same build gives byte-identical bags. The
# bags also hold the plans the Navigator published during the run (not its
# height maps: replay makes them again), so a change to the Navigator, its
# default parameters or the simulator changes them (the replay tests always
# run the current Navigator over the recorded inputs).
#
# Usage: scripts/make-bags.sh [FAMILY...]   (default: every family below)
# Runs from any working directory. hdl_map is skipped, with a note, when
# the real-terrain folder ../shared/data (beside the repository;
# HEXNAV_REAL_TERRAIN names another) is missing.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"

# The recording settings (bags/README.md lists them too).
seed=0
time_limit_s=8
# The stairs run is longer: the replay test needs plans made with the
# risers in view.
stairs_time_limit_s=14
lidar_azimuth_step_deg=2.0
lidar_rate_hz=5
# The folder holding hdl_localization_map2.pcd (for hdl_map).
real_terrain="${HEXNAV_REAL_TERRAIN:-$repo/../shared/data}"

all_families=(stairs uneven u_turn narrow left_turn hills hdl_map)
if [ "$#" -gt 0 ]; then
    families=("$@")
else
    families=("${all_families[@]}")
fi

cargo build --locked

for family in "${families[@]}"; do
    extra=()
    if [ "$family" = hdl_map ]; then
        if [ ! -f "$real_terrain/hdl_localization_map2.pcd" ]; then
            echo "make-bags: skipping hdl_map: $real_terrain/hdl_localization_map2.pcd is missing" >&2
            continue
        fi
        extra=(--real-terrain "$real_terrain")
    fi
    out="bags/sim_$family"
    echo "make-bags: $out" >&2
    # Exit 4 = the goal was not reached within the time limit: expected for
    # these short recordings, and the bag is complete.
    status=0
    cargo run --locked --quiet -- sim \
        --family "$family" \
        --seed "$seed" \
        --time-limit "$([ "$family" = stairs ] && echo "$stairs_time_limit_s" || echo "$time_limit_s")" \
        --lidar-azimuth-step-deg "$lidar_azimuth_step_deg" \
        --lidar-rate-hz "$lidar_rate_hz" \
        --exclude-topics /hexnav/height_map \
        --out "$out" \
        --png none \
        --force \
        --json \
        "${extra[@]}" || status=$?
    if [ "$status" -ne 0 ] && [ "$status" -ne 4 ]; then
        echo "make-bags: hexnav sim --family $family failed (exit $status)" >&2
        exit "$status"
    fi
done

du -sh bags/sim_* >&2
du -sh bags >&2
