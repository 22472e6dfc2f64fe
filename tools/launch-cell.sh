#!/usr/bin/env bash
# Starts a cell by hand, one process at a time, the way a process group is launched
# from a script, and stops the whole group (agents first, then the sim) when the
# script exits: on Ctrl-C, SIGTERM, `cellctl down CELL`, or when a process fails.
#
#   tools/launch-cell.sh [CELL_FILE]
#
# CELL_BIN_DIR picks the binaries (default: target/release, else target/debug);
# CELL_STATE_DIR the state root (default: $XDG_STATE_HOME/assembly-cell).
set -uo pipefail

top=$(cd "$(dirname "$0")/.." && pwd)
bin=${CELL_BIN_DIR:-}
if [ -z "$bin" ]; then
  for profile in release debug; do
    if [ -x "$top/target/$profile/cellctl" ]; then bin="$top/target/$profile"; break; fi
  done
fi
if [ -z "$bin" ] || [ ! -x "$bin/cellctl" ]; then
  echo "launch-cell: no binaries: build first (cargo build --release --workspace)" >&2
  exit 2
fi

cell_args=()
check_args=()
if [ $# -ge 1 ]; then
  cell_args=(--cell "$1")
  check_args=("$1")
fi
# A bad cell file is refused before anything starts.
name=$("$bin/cellctl" check "${check_args[@]}" --name) || exit 2
agents=$("$bin/cellctl" check "${check_args[@]}" --agents) || exit 2

state=${CELL_STATE_DIR:-${XDG_STATE_HOME:-$HOME/.local/state}/assembly-cell}
run="$state/$name/run"
mkdir -p "$run"
chmod 700 "$state" "$state/$name" "$run" 2>/dev/null || true
# The cell's lock, as cellctl up takes it: two cells never share one folder.
exec 9>"$state/$name/lock"
if ! flock -n 9; then
  echo "launch-cell: cell $name is already up (its folder $state/$name is locked); cellctl down $name stops it" >&2
  exit 2
fi
echo $$ > "$run/supervisor.pid"
export CELL_STDERR_IS_LOG=1 CELL_STATE_DIR="$state"

sim_pid=
agent_pids=()
stopping=
# SIGTERM to the given pids; SIGKILL for any still running after 5 s.
stop_pids() {
  [ $# -eq 0 ] && return
  kill -TERM "$@" 2>/dev/null
  for _ in $(seq 50); do
    alive=0
    for p in "$@"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for p in "$@"; do
    if kill -0 "$p" 2>/dev/null; then
      echo "launch-cell: pid $p did not stop in 5 s: killed" >&2
      kill -KILL "$p" 2>/dev/null
    fi
    wait "$p" 2>/dev/null
  done
}
stop() {
  [ -n "$stopping" ] && return
  stopping=1
  trap - INT TERM
  echo "launch-cell: stopping cell $name" >&2
  stop_pids "${agent_pids[@]}"
  [ -n "$sim_pid" ] && stop_pids "$sim_pid"
  rm -f "$run/supervisor.pid"
  # Removes what a killed process left in shared memory.
  "$bin/cellctl" down "$name" --timeout 5s >/dev/null 2>&1
  echo "launch-cell: cell $name is down" >&2
}
trap 'stop; exit 0' INT TERM
trap stop EXIT

"$bin/cell-sim" "${cell_args[@]}" --run-dir "$run" 2>>"$run/sim.log" &
sim_pid=$!
: > "$run/pids"
echo "sim $sim_pid" >> "$run/pids"
while read -r kind id; do
  [ -z "$kind" ] && continue
  "$bin/cell-agent" "${cell_args[@]}" --run-dir "$run" "$kind" --id "$id" 2>>"$run/$kind-$id.log" &
  agent_pids+=($!)
  echo "$kind-$id $!" >> "$run/pids"
done <<< "$agents"
echo "launch-cell: cell $name up (sim pid $sim_pid, agents ${agent_pids[*]}); logs in $run" >&2

# Until a signal, or until any process of the group ends.
wait -n
echo "launch-cell: a process of the cell ended; stopping the rest" >&2
exit 1
