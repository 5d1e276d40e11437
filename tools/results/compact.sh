#!/bin/sh
# Compacts a decided study folder so that results/ stays small (issue 17:
# results/ tracks <= 15 MB): every run's curve.csv is gzipped in place
# (gzip -9n: no name or time stamp, so the same curve gives the same bytes;
# `rsddpg plot` and the report read curve.csv.gz as they read curve.csv) and
# the policy files (policy.json, final_policy.json) leave the tree, with a
# POLICIES.md that says how to bring one back. STUDY.md, study.csv,
# study.png, eval/, extra/ and each run's config.json and summary.json stay.
#
# --drop-curves (for screening studies whose figure and table are all that
# is read) takes the gzipped curves out of the tree as well; they must be
# committed first, and POLICIES.md names the commit that still holds them.
#
#   sh tools/results/compact.sh results/studies/real-loop-3 [--keep-policies | --drop-curves]
set -eu
dir=${1:?usage: compact.sh STUDY_DIR [--keep-policies | --drop-curves]}
keep=${2:-}
case "$keep" in
    "" | --keep-policies | --drop-curves) ;;
    *) echo "compact.sh: unknown option $keep (--keep-policies or --drop-curves)" >&2; exit 2 ;;
esac
[ -f "$dir/plan.json" ] || { echo "compact.sh: $dir/plan.json not found (not a study folder)" >&2; exit 2; }
if [ -f "$dir/study.lock" ]; then
    echo "compact.sh: $dir/study.lock exists: a runner may be using the study" >&2; exit 2
fi
name=$(basename "$dir")
if [ "$keep" = "--drop-curves" ]; then
    # The curves leave only from a compacted, committed folder, so that the
    # commit named in POLICIES.md holds every one of them.
    if ls "$dir"/runs/*/*/curve.csv > /dev/null 2>&1; then
        echo "compact.sh: $dir has plain curve.csv files: compact it and commit first" >&2; exit 2
    fi
    if ! git diff --quiet HEAD -- "$dir" || [ -n "$(git ls-files --others --exclude-standard -- "$dir")" ]; then
        echo "compact.sh: $dir has uncommitted changes: commit them first, so that a commit holds the curves" >&2; exit 2
    fi
fi
curves=0
policies=0
for c in "$dir"/runs/*/*/curve.csv; do
    [ -f "$c" ] || continue
    gzip -9nf "$c"
    curves=$((curves + 1))
done
if [ "$keep" != "--keep-policies" ]; then
    for p in "$dir"/runs/*/*/policy.json "$dir"/runs/*/*/final_policy.json; do
        [ -f "$p" ] || continue
        rm "$p"
        policies=$((policies + 1))
    done
    if [ "$policies" -gt 0 ] && [ ! -f "$dir/POLICIES.md" ]; then
        cat > "$dir/POLICIES.md" <<MD
# Where the policy files went

The policy files of this study (\`policy.json\`, \`final_policy.json\`) were
taken out of the tree to keep \`results/\` small (issue 17: results/ tracks
≤ 15 MB), and each run's \`curve.csv\` is gzipped (\`curve.csv.gz\`; \`rsddpg
plot\` reads it as it reads curve.csv, \`zcat\` shows it). Everything else
stays: \`STUDY.md\`, \`study.csv\`, \`study.png\`, the evaluation cache under
\`eval/\`, and each run's \`config.json\` and \`summary.json\`.

A run is reproducible bit for bit from its config and seed on the same
machine, so a missing policy comes back with the study runner (the folder's
\`summary.json\` marks it complete, so move the run folder aside first):

    rsddpg study run results/studies/$name --index I

(\`plan.json\` lists each job's index, variant, seed and run folder.)
MD
    fi
fi
if [ "$curves" -gt 0 ] && [ -f "$dir/POLICIES.md" ] && ! grep -q "curve.csv.gz" "$dir/POLICIES.md"; then
    cat >> "$dir/POLICIES.md" <<MD

Each run's \`curve.csv\` is gzipped as well (\`curve.csv.gz\`, \`gzip -9n\`):
\`rsddpg plot\` reads it as it reads curve.csv, \`zcat\` shows it.
MD
fi
dropped=0
if [ "$keep" = "--drop-curves" ]; then
    commit=$(git rev-parse --short=12 HEAD)
    for c in "$dir"/runs/*/*/curve.csv.gz; do
        [ -f "$c" ] || continue
        git ls-files --error-unmatch "$c" > /dev/null 2>&1 || { echo "compact.sh: $c is not tracked" >&2; exit 2; }
        rm "$c"
        dropped=$((dropped + 1))
    done
    if [ "$dropped" -gt 0 ]; then
        cat >> "$dir/POLICIES.md" <<MD

The learning curves (\`curve.csv.gz\`) left the tree too (results/ tracks
≤ 15 MB, issue 17); \`study.png\` and \`study.csv\` show what they held. The
last commit that holds them is $commit:
\`git checkout $commit -- $dir/runs\` brings them back.
MD
    fi
fi
echo "compact.sh: $dir: $curves curves gzipped, $policies policy files removed, $dropped curves dropped"
