# Shared by scripts/planners.sh and scripts/ablation.sh (sourced, not run):
# suites of `hexnav bench-nav` on one split into one folder, kept when
# already there with the same settings, then set side by side.

# suites_init OUT SPLIT COUNT SKIP [NOTE]: the folder and its settings
# (written to OUT/settings with NOTE; a folder holding other settings is
# refused).
suites_init() {
    suites_out="$1"
    suites_args=(--split "$2" --count "$3" --skip "$4")
    if [[ -n "${JOBS:-}" ]]; then
        suites_args+=(--jobs "$JOBS")
    fi
    local real="${HEXNAV_REAL_TERRAIN:-$repo/../shared/data}"
    if [[ -d "$real" ]]; then
        suites_args+=(--real-terrain "$(realpath "$real")")
    else
        echo "note: $real missing: no real-terrain worlds" >&2
    fi
    if [[ -z "${HEXNAV:-}" ]]; then
        cargo build --release --locked --quiet
        HEXNAV="$repo/target/release/hexnav"
    fi
    mkdir -p "$suites_out"
    local settings="${suites_args[*]} ${5:-}"
    if [[ -f "$suites_out/settings" && "$(cat "$suites_out/settings")" != "$settings" ]]; then
        echo "$suites_out holds suites run with: $(cat "$suites_out/settings")" >&2
        echo "not with: $settings; choose another folder" >&2
        exit 2
    fi
    echo "$settings" >"$suites_out/settings"
    suites_compare=()
}

# suite NAME [-p NAME:=VALUE ...]: one suite into OUT/NAME (kept if there).
suite() {
    local name="$1"
    shift
    suites_compare+=("$name=$suites_out/$name")
    if [[ -f "$suites_out/$name/runs.json" ]]; then
        echo "== $name: kept from an earlier run" >&2
        return
    fi
    echo "== $name: ${suites_args[*]} $*" >&2
    # A run that could not run is reported and left out; the others stay.
    "$HEXNAV" bench-nav -q "${suites_args[@]}" --out "$suites_out/$name" "$@" ||
        echo "$name: some runs could not run (above)" >&2
}

# compare_suites: every suite so far side by side, into OUT/compare.md
# (and with README_BLOCK set, into that block of the README).
compare_suites() {
    "$HEXNAV" bench-nav --out "$suites_out" --compare "${suites_compare[@]}"
    if [[ -n "${README_BLOCK:-}" ]]; then
        python3 "$repo/scripts/readme_tables.py" "$README_BLOCK=$suites_out/compare.md"
    fi
}
