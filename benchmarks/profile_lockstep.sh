#!/usr/bin/env bash
# Profile every process of one lockstep heli_experiment case with py-spy (sampling, no code change).
# py-spy is a profiling tool, not a project dependency: `pip install py-spy` into the venv first.
#
# Usage: source ./env.sh && bash benchmarks/profile_lockstep.sh [OUT_DIR] [SECONDS] [--isolated]
# (default: the composed heli_stack process heli_experiment runs; --isolated: one per node)
# Writes OUT_DIR/<process>.txt (py-spy --format raw: collapsed stacks) and prints, per process,
# the share of samples in its top functions (self time, --nonblocking, idle samples excluded).
set -euo pipefail
out=${1:-/tmp/heli_profile}
secs=${2:-10}
iso=${3:-}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
heli_experiment "$here/../config/scenarios/paper.yaml" --out "$out/run" --no-plots \
    --case sensor_additive__super_twisting $iso > "$out/experiment.log" 2>&1 &
exp=$!
# wait until the sim is stepping (the runner prints progress once unpaused)
for _ in $(seq 1 600); do
    grep -q 'x real time' "$out/experiment.log" 2>/dev/null && break
    sleep 0.1
done
pids=()
names="heli_stack"
[ "$iso" = --isolated ] && names="heli_sim_node heli_fault_injector heli_smc_controller heli_record"
for name in $names; do
    pid=$(pgrep -P "$exp" -f "lib/[a-z_]+/$name")   # this case's process, not another run's
    py-spy record --nonblocking --format raw -r 200 -d "$secs" -p "$pid" \
        -o "$out/$name.txt" > /dev/null 2>&1 &
    pids+=($!)
done
py-spy record --nonblocking --format raw -r 200 -d "$secs" -p "$exp" -o "$out/heli_experiment.txt" \
    > /dev/null 2>&1 &
pids+=($!)
wait "${pids[@]}" || true
wait "$exp" || true
python "$here/spy_summary.py" "$out"/*.txt
