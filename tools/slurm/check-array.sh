#!/usr/bin/env bash
# Runs the tiny study (2 variants x 2 seeds, as tests/ray) as a Slurm array
# and locally, and checks that the run folders are byte-identical. Needs a
# running Slurm (e.g. one-node.sh). Usage: tools/slurm/check-array.sh RSDDPG FMU
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bin="$(realpath "${1:?usage: check-array.sh RSDDPG_BIN FMU}")"
fmu="$(realpath "${2:?usage: check-array.sh RSDDPG_BIN FMU}")"
work="$(mktemp -d)"
cat > "$work/study.json" <<'JSON'
{"name": "tiny", "preset": "rs-ddpg",
 "set": {"episode_steps": 50, "eval_every": 2, "eval_states": 2, "warmup_steps": 50,
         "batch_size": 16, "actor_hidden": [16, 16], "critic_hidden": [16, 16]},
 "episodes": 4, "seeds": [0, 1],
 "variants": [{"name": "base"}, {"name": "sharp", "set": {"k_eta": 20.0}}],
 "evaluation": {"mc_runs": 8, "mc_seed": 2027}}
JSON
for d in local slurm; do "$bin" study plan "$work/study.json" --out "$work/$d"; done
t0=$(date +%s.%N)
"$bin" study run "$work/local" --jobs 1 --fmu "$fmu"
t1=$(date +%s.%N)
(cd "$work" && RSDDPG="$bin" RSDDPG_FMU="$fmu" sbatch --wait --array=0-3 "$here/study-array.sbatch" "$work/slurm")
t2=$(date +%s.%N)
diff -r "$work/local/runs" "$work/slurm/runs"
echo "check-array: identical run folders; local --jobs 1 $(echo "$t1 - $t0" | bc) s, Slurm array $(echo "$t2 - $t1" | bc) s ($work)"
