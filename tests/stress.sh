#!/usr/bin/env bash
# tests/stress.sh [N]: runs the multi-process tests (package cell-tests) N times
# (default 4: about 18 minutes on 2 cores) beside two busy loops that keep both
# cores loaded, as a busy CI machine would, and lists every failure: the run, the
# test, and the folder its log and (CELL_TEST_KEEP) its cell were kept in.
# Exit code 0 only when every run passed.
set -u
n=${1:-4}
case "$n" in
  ''|*[!0-9]*) echo "usage: tests/stress.sh [N]   (N: how many runs, a whole number)" >&2; exit 2 ;;
esac
cd "$(dirname "$0")/.."
cargo build --workspace --bins --tests --locked -q || exit 1

out=$(mktemp -d "${TMPDIR:-/tmp}/cell-stress.XXXXXX")
busy=()
stop_busy() {
  # Only the loops this script started, by pid.
  for p in "${busy[@]}"; do kill "$p" 2>/dev/null; done
  wait 2>/dev/null
}
trap stop_busy EXIT
trap 'exit 130' INT TERM
for _ in 1 2; do
  bash -c 'while :; do :; done' &
  busy+=($!)
done

failed=0
start=$(date +%s)
for i in $(seq 1 "$n"); do
  log="$out/run-$i.log"
  t0=$(date +%s)
  if CELL_TEST_KEEP=1 cargo test -p cell-tests --locked -q >"$log" 2>&1; then
    echo "run $i/$n: passed ($(( $(date +%s) - t0 )) s)"
  else
    failed=$((failed + 1))
    echo "run $i/$n: FAILED ($(( $(date +%s) - t0 )) s), log $log"
    # The failing tests, and the folders they kept.
    grep -E '^---- .* stdout ----$' "$log" | sed -E 's/^---- (.*) stdout ----$/    failed: \1/'
    grep -E '^kept for inspection: ' "$log" | sed 's/^/    /'
  fi
done
echo "$failed of $n runs failed in $(( $(date +%s) - start )) s; logs in $out"
[ "$failed" -eq 0 ]
