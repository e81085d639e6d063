#!/usr/bin/env bash
# Every benchmark, one after the other (never in parallel: 2 shared cores); raw outputs go to
# benchmarks/out/*.txt, the summary with baselines and readings is benchmarks/results.md
# (edited by hand from these outputs: figures on a shared machine need a reading).
# `make bench` runs this after `make setup`. BENCH_QUICK=1 for a short smoke pass.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out="$here/out"
mkdir -p "$out"
quick=${BENCH_QUICK:-0}
if [ "$quick" = 1 ]; then reps=1; steps=500; mc_runs=100; else reps=3; steps=2000; mc_runs=1000; fi
# heli_score on a synthetic long bag (cached in $TMPDIR/heli-bench-score: 1.2 GB for the hour)
if [ "$quick" = 1 ]; then score_args=(--minutes 5 --repeats 1 --scaling 1,5)
else score_args=(--minutes 60 --repeats 3 --scaling 10,30,60 --plots); fi

machine() {
    echo "date: $(date -u +%FT%TZ)"
    echo "nproc: $(nproc); cpu: $(lscpu | sed -n 's/^Model name: *//p' | head -1)"
    echo "loadavg: $(cut -d' ' -f1-3 /proc/loadavg)"
}

{ machine; python "$here/bench_model.py" --repeats "$reps"; } 2>&1 | tee "$out/model.txt"
{ machine; python "$here/bench_montecarlo.py" --repeats "$reps" --runs "$mc_runs"; } 2>&1 \
    | tee "$out/montecarlo.txt"
# lockstep: bare chains and the graph (one process per node, and composed in heli_stack) in the
# same run, default executor; then the isolated graph with HELI_EXECUTOR=events
{ machine; python "$here/bench_lockstep.py" --steps "$steps" --repeats "$reps" \
    --variants bare-single,bare-events,bare-composed,graph,graph-rec,stack,stack-rec; } 2>&1 \
    | tee "$out/lockstep.txt"
{ machine; python "$here/bench_lockstep.py" --steps "$steps" --repeats "$reps" \
    --variants bare-events,graph,graph-rec --executor events; } 2>&1 \
    | tee "$out/lockstep-events.txt"
# the whole command of the 50 s paper case, composed (default) and --isolated
{ machine; python "$here/bench_case.py" --repeats "$reps"; } 2>&1 | tee "$out/paper-case.txt"
# heli_score on a one-hour 200 Hz bag beside rosbags deserialisation (writes out/score-hour.txt)
{ machine; python "$here/bench_score_hour.py" "${score_args[@]}" --out "$out/score-hour.txt"; } 2>&1
echo "raw outputs in $out; summary: $here/results.md"
