# Sourced by scripts/run and scripts/test: create or reuse .venv and install mep_ros into it
# with the pinned dependencies (constraints.txt). Needs only Python >= 3.10 on PATH.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${MEP_VENV:-$ROOT/.venv}"
PY_BOOT="${PYTHON:-}"
if [ -z "$PY_BOOT" ]; then
  for cand in python3.11 python3.12 python3.10 python3.13 python3; do
    if command -v "$cand" >/dev/null 2>&1; then PY_BOOT="$cand"; break; fi
  done
fi
[ -n "$PY_BOOT" ] || { echo "mep_ros: no python3 found on PATH (need Python 3.10-3.13)" >&2; exit 2; }
if [ ! -x "$VENV/bin/python" ]; then
  echo "mep_ros: creating virtual environment $VENV with $PY_BOOT" >&2
  "$PY_BOOT" -m venv "$VENV"
fi
PY="$VENV/bin/python"
# Reinstall only when what we install from changed.
STAMP="$VENV/.mep_ros_installed"
WANT="$(cat "$ROOT/constraints.txt" "$ROOT/setup.py" "$ROOT/package.xml" | "$PY" -c 'import hashlib,sys;print(hashlib.sha256(sys.stdin.buffer.read()).hexdigest())')"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
  echo "mep_ros: installing dependencies (pinned by constraints.txt) into $VENV ..." >&2
  "$PY" -m pip install -q --disable-pip-version-check --upgrade pip setuptools wheel >&2
  "$PY" -m pip install -q --disable-pip-version-check -c "$ROOT/constraints.txt" -e "$ROOT[ros,build,dev,cluster,stacks]" >&2
  echo "$WANT" > "$STAMP"
fi
# The typed interfaces (mep_msgs) are a rosidl package: built with cmake into the venv.
source "$ROOT/scripts/build_interfaces.sh"
# Keep DDS on this machine unless the caller said otherwise; never export the wheels' guard.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE || true
