#!/usr/bin/env bash
# The sweep benchmark of BENCHMARKS.md: 10,000 points of the right-angle scene (reduced model,
# 3 modes + static corrections, dt = 1e-2; spin rate 0.1-10 rad/s by 0.1 x beam 2 length
# 0.05-5 m by 0.05), with 1 job and with 2, side by side. Prints the wall-clock of each.
#
#   cargo build --release && bench/sweep.sh
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
date -u +"measured %Y-%m-%d on $(nproc) cores"
for jobs in 1 2; do
  start=$(date +%s%N)
  target/release/flexbeam sweep bench/scenes/right_angle_sweep.toml --set motion.omega_s=0.1:10:0.1 \
    --set 'beam[2].length=0.05:5:0.05' --jobs "$jobs" --out "$out/jobs$jobs" -q
  end=$(date +%s%N)
  rows=$(($(wc -l < "$out/jobs$jobs/right_angle_sweep/sweep.csv") - 1))
  echo "jobs $jobs: $rows points in $(( (end - start) / 1000000 )) ms"
done
cmp "$out/jobs1/right_angle_sweep/sweep.csv" "$out/jobs2/right_angle_sweep/sweep.csv" && echo "sweep.csv identical for 1 and 2 jobs"
