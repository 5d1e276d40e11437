#!/bin/bash
# An rsddpg study as a Slurm job array: array task I runs job I of
# STUDY_DIR/plan.json (`rsddpg study run STUDY_DIR --index I`). A complete job
# is skipped, a killed or requeued one resumes from its checkpoint, a job
# another runner holds refuses (its lock file). STUDY_DIR must be on a file
# system every node sees at the same path.
#
#   rsddpg study plan STUDY.json --out STUDY_DIR
#   N=$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["jobs"]))' STUDY_DIR/plan.json)
#   sbatch --array=0-$((N - 1)) tools/slurm/study-array.sbatch STUDY_DIR
#   # (--array=0-$((N - 1))%8 runs at most 8 at a time)
#   rsddpg study summarize STUDY_DIR
#
# Environment: RSDDPG (the binary; default `rsddpg` on PATH), RSDDPG_FMU (the
# .fmu; default the binary's own lookup).
#SBATCH --job-name=rsddpg-study
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --requeue
# Ctrl-C two minutes before the time limit: the job checkpoints and stops;
# the next submission (or a requeue) resumes it.
#SBATCH --signal=B:INT@120
#SBATCH --output=rsddpg-study-%A_%a.out
set -euo pipefail
dir="${1:?usage: sbatch --array=0-(N-1) study-array.sbatch STUDY_DIR}"
fmu=()
if [ -n "${RSDDPG_FMU:-}" ]; then fmu=(--fmu "$RSDDPG_FMU"); fi
exec "${RSDDPG:-rsddpg}" study run "$dir" --index "${SLURM_ARRAY_TASK_ID:?not a job array task}" "${fmu[@]}"
