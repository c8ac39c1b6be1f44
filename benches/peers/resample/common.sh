# Sourced by run.sh and models.sh (with `root` set to the repository): builds the pss side
# of the resampling comparison and defines what both scripts measure with.
#   pss   the `pss` binary: $PSS when set, else built here (release);
#   peer  the `resample_peer` example (uniformity, seeded subsets);
#   err A B [options]: `pss distance A B` as "mean / RMS / max (% diag) (N failed)".
(cd "$root" && cargo build --release -q -p pss-mls --example resample_peer)
if [ -n "${PSS:-}" ]; then
    pss="$PSS"
else
    (cd "$root" && cargo build --release -q --bin pss)
    pss="${CARGO_TARGET_DIR:-$root/target}/release/pss"
fi
peer="${CARGO_TARGET_DIR:-$root/target}/release/examples/resample_peer"

err() {
    "$pss" distance "$@" --json --quiet |
        jq -r '([.mean_relative, .rms_relative, .max_relative] | map(. * 1e5 | round / 1e3 | tostring) | join(" / ")) + " (\(.failed) failed)"'
}
