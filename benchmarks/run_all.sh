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
if [ "$quick" = 1 ]; then reps=1; steps=500; mc_runs=100; rt_s=60; rt_base=20; rt_events=30
else reps=3; steps=2000; mc_runs=1000; rt_s=600; rt_base=60; rt_events=120; fi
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
# (stack: intra-process delivery, stack-dds: every message through DDS, issue 22)
{ machine; python "$here/bench_lockstep.py" --steps "$steps" --repeats "$reps"; } 2>&1 \
    | tee "$out/lockstep.txt"
# the per-step Python of the loop's pure parts, without DDS (issue 22)
{ machine; python "$here/bench_controller_core.py"; } 2>&1 | tee "$out/controller-core.txt"
{ machine; python "$here/bench_sim_step.py"; } 2>&1 | tee "$out/sim-step.txt"
{ machine; python "$here/bench_lockstep.py" --steps "$steps" --repeats "$reps" \
    --variants bare-events,graph,graph-rec --executor events; } 2>&1 \
    | tee "$out/lockstep-events.txt"
# realtime at 200 Hz: bare baselines before and after the graph, same run; then HELI_EXECUTOR=events
# (the script writes its table, with date, CPU and uptime at start and end, to --out itself)
python "$here/bench_realtime.py" --seconds "$rt_s" --baseline-seconds "$rt_base" \
    --executor single --out "$out/realtime.txt"
python "$here/bench_realtime.py" --seconds "$rt_events" --baseline-seconds "$rt_base" \
    --executor events --out "$out/realtime-events.txt"
# the same with every process SCHED_FIFO (needs CAP_SYS_NICE; skipped without)
if chrt -f 10 true 2>/dev/null; then
  for ex in single events; do
    python "$here/bench_realtime.py" --seconds "$rt_events" --baseline-seconds "$rt_base" \
        --executor "$ex" --chrt 10 --out "$out/realtime-fifo$([ "$ex" = events ] && echo -events).txt"
  done
fi
# the whole command of the 50 s paper case: composed (intra-process), composed through DDS, --isolated
{ machine; python "$here/bench_case.py" --repeats "$reps"; } 2>&1 | tee "$out/paper-case.txt"
# heli_score on a one-hour 200 Hz bag beside rosbags deserialisation (writes out/score-hour.txt)
{ machine; python "$here/bench_score_hour.py" "${score_args[@]}" --out "$out/score-hour.txt"; } 2>&1
echo "raw outputs in $out; summary: $here/results.md"
