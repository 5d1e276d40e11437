#!/bin/sh
# The real-loop-2 policies on the sensor-noise and latency scenarios (1000
# Monte Carlo starts each, seed 2027; latency at 0, 10, 20, 30, 40 ms), and
# the cascade beside them: JSON summaries here. Run from the repository root:
#   sh results/studies/real-loop-2/extra/run.sh [path/to/rsddpg]
set -e
B=${1:-target/release/rsddpg}
D=results/studies/real-loop-2/extra
for c in cascade pd results/studies/real-loop-2/runs/kw01-noprec-600ep/seed0/policy.json results/studies/real-loop-2/runs/kw01-noprec-600ep/seed1/policy.json results/studies/real-loop-2/runs/kw01-noprec-600ep/seed2/policy.json results/studies/real-loop-2/runs/kw01-noprec-600ep/seed3/policy.json results/studies/real-loop-2/runs/kw01-noprec-600ep/seed4/policy.json; do
  n=$(echo "$c" | sed 's|.*/\(seed[0-9]\)/policy.json|\1|')
  for sc in sensor-noise latency; do
    "$B" evaluate --controller "$c" --scenario $sc --seed 2027 --json > "$D/$n-$sc.json"
  done
done
