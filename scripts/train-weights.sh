#!/usr/bin/env bash
# Trains the bundled capability weights again, each with the recipe it was
# made with, into params/ (or OUT_DIR): the one command behind every file in
# params/capability-*.safetensors. Every map, trajectory, initial weight
# and batch is drawn from the seed (1, the default).
#
# Usage: scripts/train-weights.sh [WEIGHT...]   (default: every one)
#   maze-news     hexnav train --env maze --mechanism news               ~20 s
#   maze-moore    hexnav train --env maze --mechanism moore              ~20 s
#   terrain       hexnav train --env terrain --loss ce --continuous
#                 --steps 128000                                         ~70 min
#   hexapod       hexnav train --env hexapod                             ~10 min
# Environment: OUT_DIR (default params), HEXNAV (default: the release
# build, built first). Each runs on one thread (RAYON_NUM_THREADS=1, the
# fastest for this size); give two weights and they run one after another.
set -euo pipefail

out_dir="$(realpath -m "${OUT_DIR:-params}")"
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
recipe() {
    case "$1" in
        maze-news) args=(--env maze --mechanism news) ;;
        maze-moore) args=(--env maze --mechanism moore) ;;
        terrain) args=(--env terrain --loss ce --continuous --steps 128000) ;;
        hexapod) args=(--env hexapod) ;;
        *) return 1 ;;
    esac
}
weights=("$@")
((${#weights[@]})) || weights=(maze-news maze-moore terrain hexapod)
for w in "${weights[@]}"; do
    recipe "$w" || { echo "unknown weight '$w' (maze-news, maze-moore, terrain, hexapod)" >&2; exit 2; }
done
if [[ -z "${HEXNAV:-}" ]]; then
    cargo build --release --locked --quiet
    HEXNAV="$repo/target/release/hexnav"
fi
export RAYON_NUM_THREADS=1
mkdir -p "$out_dir"
for w in "${weights[@]}"; do
    recipe "$w"
    echo "== $w: hexnav train ${args[*]}" >&2
    "$HEXNAV" train "${args[@]}" --out "$out_dir/capability-$w.safetensors"
done
