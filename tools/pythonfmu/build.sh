#!/usr/bin/env bash
# Builds target/fmu/<Model>.fmu from tools/pythonfmu/<Model>.py with
# pythonfmu (PyPI, FMI 2.0), or from tools/pythonfmu3/<Model>.py with
# pythonfmu3 (PyPI, FMI 3.0): FMUs exported by another tool, for
# tests/tests/pythonfmu.rs, tests/tests/pythonfmu3.rs and the tasks over
# them (MassSpringDamper, CoupledLags, CartPole, HeatedTank, InverseResponse;
# MassSpringDamper3).
# Creates <workspace>/.venv-pythonfmu (or .venv-pythonfmu3) with the pinned
# exporter of that folder's requirements.txt when missing (reinstalls when
# it changed).
# Usage: tools/pythonfmu/build.sh [Model]   (default MassSpringDamper; prints
# the venv's python, then the .fmu, on stdout)
set -euo pipefail
model="${1:-MassSpringDamper}"
tools="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ -f "$tools/pythonfmu/$model.py" ]; then
    exporter=pythonfmu
elif [ -f "$tools/pythonfmu3/$model.py" ]; then
    exporter=pythonfmu3
else
    echo "build.sh: no model $tools/pythonfmu/$model.py or $tools/pythonfmu3/$model.py" >&2
    exit 2
fi
here="$tools/$exporter"
root="$(cd "$here/../.." && pwd)"
if [ "$exporter" = pythonfmu ]; then
    venv="${RSDDPG_PYTHONFMU_VENV:-$root/.venv-pythonfmu}"
else
    venv="${RSDDPG_PYTHONFMU3_VENV:-$root/.venv-pythonfmu3}"
fi
req="$here/requirements.txt"
python="$venv/bin/python"
if [ ! -x "$python" ]; then
    echo "build.sh: creating $venv" >&2
    "${RSDDPG_BOOTSTRAP_PYTHON:-python3}" -m venv "$venv" >&2
fi
stamp="$venv/.rsddpg-$exporter-requirements.txt"
if ! cmp -s "$req" "$stamp" 2>/dev/null; then
    echo "build.sh: pip install -r tools/$exporter/requirements.txt" >&2
    "$python" -m pip install --disable-pip-version-check -q -r "$req" >&2
    cp "$req" "$stamp"
fi
# The FMU's binary needs the libpython of this interpreter at run time (it
# does not link it): fail here, clearly, if there is none.
"$python" - <<'PY'
import os, sys, sysconfig as s
lib = os.path.join(s.get_config_var("LIBDIR") or "", s.get_config_var("INSTSONAME") or "")
if not s.get_config_var("Py_ENABLE_SHARED") or not os.path.isfile(lib):
    sys.exit(f"build.sh: {sys.executable} has no shared libpython ({lib} missing): pythonfmu "
             "FMUs need it outside a Python host (Debian/Ubuntu: apt-get install "
             f"libpython{sys.version_info[0]}.{sys.version_info[1]}; or a Python built "
             "with --enable-shared, via RSDDPG_BOOTSTRAP_PYTHON)")
PY
out="$root/target/fmu"
mkdir -p "$out"
tmp="$(mktemp -d "$out/.pythonfmu-XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
# canGetAndSetFMUstate / canSerializeFMUstate: pythonfmu and pythonfmu3
# implement both (the registered variables as a dict / JSON), off unless
# asked for.
(cd "$here" && "$venv/bin/$exporter" build -f "$model.py" -d "$tmp" \
    --handle-state --serialize-state >&2)
mv "$tmp/$model.fmu" "$out/$model.fmu"
echo "build.sh: wrote $out/$model.fmu" >&2
echo "$python"
echo "$out/$model.fmu"
