#!/bin/sh
# A real-loop study's finished policies (every run whose summary.json says it
# completed) on the sensor-noise and latency scenarios (1000 Monte Carlo
# starts each, seed 2027; latency at 0, 10, 20, 30, 40 ms), and the cascade
# and PD beside them (and their deployment scenario, the goals' reference): JSON summaries in STUDY/extra/
# (<variant>-<seed>-<scenario>.json; files already there are kept). Run from
# the repository root:
#   sh tools/real-loop/extra.sh results/studies/real-loop-4 [path/to/rsddpg]
set -e
S=${1:?usage: extra.sh STUDY_DIR [RSDDPG]}
B=${2:-target/release/rsddpg}
D=$S/extra
mkdir -p "$D"
for c in cascade pd; do
  for sc in sensor-noise latency deployment; do
    [ -s "$D/$c-$sc.json" ] || "$B" evaluate --controller $c --scenario $sc --seed 2027 --json > "$D/$c-$sc.json"
  done
done
for p in "$S"/runs/*/seed*/policy.json; do
  run=$(dirname "$p")
  grep -q '"stopped": false' "$run/summary.json" 2>/dev/null || continue
  n=$(basename "$(dirname "$run")")-$(basename "$run")
  for sc in sensor-noise latency; do
    [ -s "$D/$n-$sc.json" ] || "$B" evaluate --controller "$p" --scenario $sc --seed 2027 --json > "$D/$n-$sc.json"
  done
done
