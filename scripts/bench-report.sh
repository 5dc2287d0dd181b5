#!/usr/bin/env bash
# Runs every criterion bench of the report, then regenerates docs/benchmarks.md, the SVG
# figures in docs/ and the README's headline table from the saved estimates.
#
#   scripts/bench-report.sh              # the full suite (about ten minutes on two cores)
#   ROTBATCH_BENCH_QUICK=1 scripts/bench-report.sh   # a quick subset: do the benches still run?
#   scripts/bench-report.sh --report-only             # only regenerate from saved results
#
# Extra arguments after `--` go to criterion (e.g. `-- peers` to run matching benchmarks).
set -euo pipefail
cd "$(dirname "$0")/.."

report_only=0
if [[ "${1:-}" == "--report-only" ]]; then
    report_only=1
    shift
fi
[[ "${1:-}" == "--" ]] && shift

if [[ $report_only == 0 ]]; then
    # A full run starts clean: results of benches that no longer exist would otherwise
    # reappear in the report. A filtered run (`-- peers`) keeps the other saved results.
    if [[ $# -eq 0 ]]; then
        rm -rf "${CARGO_TARGET_DIR:-target}/criterion"
    fi
    for b in peers compose paper; do
        if [[ -f "benches/$b.rs" ]]; then
            echo "=== cargo bench --bench $b"
            cargo bench --bench "$b" -- "$@"
        fi
    done
fi
echo "=== report"
cargo run --release --quiet --example bench_report
