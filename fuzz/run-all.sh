#!/usr/bin/env bash
# Runs each fuzz target in turn for SECONDS (default 600), one at a time, on one core, and logs
# how long it ran and how it ended to fuzz/runs.log. New corpus entries go to /tmp/fuzz-work
# (not committed); the committed seeds in fuzz/corpus/<target> are read only.
# Usage: fuzz/run-all.sh [SECONDS] [TARGET...]
set -u
cd "$(dirname "$0")"
secs=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(arena robot recording model cli urdf replay array_record protocol)
for t in "${targets[@]}"; do
    mkdir -p "/tmp/fuzz-work/$t"
    start=$(date -u +%s)
    RUSTC_BOOTSTRAP=1 cargo fuzz run "$t" "/tmp/fuzz-work/$t" "corpus/$t" -- \
        -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -max_len=8192 \
        -print_final_stats=1 > "/tmp/fuzz-work/$t.log" 2>&1
    rc=$?
    end=$(date -u +%s)
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "/tmp/fuzz-work/$t.log" | grep -o '[0-9]*$')
    echo "$(date -u +%FT%TZ) $t: ran $((end - start)) s, exit $rc, ${runs:-?} executions, corpus $(ls "/tmp/fuzz-work/$t" | wc -l)" | tee -a runs.log
done
