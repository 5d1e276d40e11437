#!/usr/bin/env bash
# The fmugym + Stable-Baselines3 anchor against rsddpg on one task file.
# Creates <workspace>/.venv-fmugym with the pinned packages of
# tools/fmugym/requirements.txt (from PyPI) when missing (reinstalls when the
# file changed), builds target/fmu/ServoMotor.fmu with `cargo xtask fmu` when
# the task's FMU is missing and no --fmu is given, and runs compare.py with the
# arguments given (see `tools/fmugym/run.sh --help`), e.g.
#   tools/fmugym/run.sh --pid --algo sac                       # the SB3 side
#   tools/fmugym/run.sh --algo none --rsddpg target/release/rsddpg   # the rsddpg side
# Results: results/fmugym/*.json and results/fmugym/table.md.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${RSDDPG_FMUGYM_VENV:-$root/.venv-fmugym}"
req="$here/requirements.txt"
python="$venv/bin/python"
if [ ! -x "$python" ]; then
    echo "run.sh: creating $venv" >&2
    "${RSDDPG_BOOTSTRAP_PYTHON:-python3}" -m venv "$venv" >&2
fi
stamp="$venv/.rsddpg-fmugym-requirements.txt"
if ! cmp -s "$req" "$stamp" 2>/dev/null; then
    echo "run.sh: pip install -r tools/fmugym/requirements.txt" >&2
    "$python" -m pip install --disable-pip-version-check -q -r "$req" >&2
    cp "$req" "$stamp"
fi
case " $* " in
    *" --fmu "*|*" --fmu="*|*" --help "*|*" -h "*|*" --table-only "*) ;;
    *)
        if [ ! -f "$root/target/fmu/ServoMotor.fmu" ] && grep -q '"../target/fmu/ServoMotor.fmu"' "$root/tasks/servo.json"; then
            echo "run.sh: building target/fmu/ServoMotor.fmu (cargo xtask fmu)" >&2
            (cd "$root" && cargo xtask fmu >&2)
        fi
        ;;
esac
cd "$root"
exec "$python" "$here/compare.py" "$@"
