#!/usr/bin/env bash
# Creates <workspace>/.venv-ray with the pinned Ray of tools/ray/requirements.txt
# (from PyPI). Idempotent: reinstalls only when requirements.txt changed.
# Usage: tools/ray/setup.sh            (prints the venv's python on stdout)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${RSDDPG_RAY_VENV:-$root/.venv-ray}"
req="$here/requirements.txt"
python="$venv/bin/python"
if [ ! -x "$python" ]; then
    echo "setup.sh: creating $venv" >&2
    "${RSDDPG_BOOTSTRAP_PYTHON:-python3}" -m venv "$venv" >&2
fi
stamp="$venv/.rsddpg-ray-requirements.txt"
if ! cmp -s "$req" "$stamp" 2>/dev/null; then
    echo "setup.sh: pip install -r tools/ray/requirements.txt" >&2
    "$python" -m pip install --disable-pip-version-check -q -r "$req" >&2
    cp "$req" "$stamp"
fi
echo "$python"
