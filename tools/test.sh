#!/usr/bin/env bash
# The test suite in two phases (make test; make test-fast runs phase 1 only):
#   1. the tests that start no process over DDS (-m "not ros"): pure cores, CLIs, bags, plots,
#      on HELI_TEST_WORKERS pytest-xdist workers (default auto: one per core); they share
#      nothing but read-only inputs and their own tmp_path, so the order does not matter.
#   2. the real-DDS process tests (-m ros), one at a time: several of them judge the realtime
#      graph's timing (band held, late answers, tick gaps), which a second test's graph on the
#      same cores would change.
# Both phases run even if the first fails; the exit code is the first failure's (5, no test
# selected, counts as success: PYTEST_ARGS may select tests of one phase only).
# Usage: tools/test.sh [fast] -- run from the project root with env.sh sourced.
set -uo pipefail
phase1=(python -m pytest test -m "not ros" -n "${HELI_TEST_WORKERS:-auto}" --durations=15)
phase2=(python -m pytest test -m ros --durations=30)
# shellcheck disable=SC2206 # PYTEST_ARGS is a list of words on purpose
args=(${PYTEST_ARGS:-})

run() {
  local name=$1
  shift
  local start=$SECONDS
  "$@" "${args[@]}"
  local rc=$?
  echo "[test] $name: exit $rc in $((SECONDS - start)) s"
  [ "$rc" -eq 5 ] && rc=0
  return "$rc"
}

total=$SECONDS
run "phase 1 (no DDS, xdist)" "${phase1[@]}"
rc=$?
if [ "${1:-}" != fast ]; then
  run "phase 2 (DDS, one at a time)" "${phase2[@]}"
  rc2=$?
  [ "$rc" -eq 0 ] && rc=$rc2
fi
echo "[test] total $((SECONDS - total)) s, exit $rc"
exit "$rc"
