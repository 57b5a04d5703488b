# Sourced by scripts/run and scripts/test: create or reuse .venv and install mep_ros into it with the pinned
# dependencies (constraints.txt), then build the typed interfaces (scripts/build_interfaces.sh). Needs only
# Python >= 3.10 on PATH (and, for the interfaces, a C/C++ compiler and Python's headers).
# Prints one line per phase with its time; the full pip and CMake output goes to $VENV/setup.log, which an
# error names. The pip install of what the interface build needs comes first; the build then runs while pip
# installs the rest. Concurrent set-ups of one venv wait for each other (flock).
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
PY="$VENV/bin/python"
SETUP_LOG="$VENV/setup.log"
STAMP="$VENV/.mep_ros_installed"
source "$ROOT/scripts/build_interfaces.sh"  # defines mep_msgs_wanted, mep_msgs_current, mep_msgs_build

# Reinstall only when what we install from changed.
mep_ros_wanted() {
  cat "$ROOT/constraints.txt" "$ROOT/setup.py" "$ROOT/package.xml" | "$PY" -c 'import hashlib,sys;print(hashlib.sha256(sys.stdin.buffer.read()).hexdigest())'
}

# One phase: run "$@" with its output appended to the log; print "<what>  <seconds> s", or name the log on failure.
mep_phase() {
  local what="$1" t0=$SECONDS rc=0
  shift
  echo "=== $what: $*" >> "$SETUP_LOG"
  "$@" >> "$SETUP_LOG" 2>&1 || rc=$?
  if [ "$rc" != 0 ]; then
    echo "mep_ros: set-up failed in '$what' (exit $rc); the last lines of $SETUP_LOG (the full log):" >&2
    tail -n 20 "$SETUP_LOG" | sed 's/^/  | /' >&2
    return "$rc"
  fi
  printf 'mep_ros:   %-46s %4d s\n' "$what" $(( SECONDS - t0 )) >&2
}

# What building mep_msgs needs (the ros and build extras of setup.py), installed before the rest.
mep_build_requirements() {
  "$PY" - "$ROOT/setup.py" <<'EOF'
import ast, sys
tree = ast.parse(open(sys.argv[1], encoding="utf-8").read())
for node in ast.walk(tree):
    if isinstance(node, ast.keyword) and node.arg == "extras_require":
        extras = ast.literal_eval(node.value)
        print("\n".join(["numpy"] + extras["ros"] + extras["build"]))
EOF
}

mep_pip() {
  "$PY" -m pip install --disable-pip-version-check --no-input -c "$ROOT/constraints.txt" "$@"
}

# The rest of the lock (constraints.txt pins every package of the venv), what is not installed yet, by
# MEP_PIP_STREAMS (3) pip processes at once with --no-deps (the lock is the resolution), then mep_ros itself
# (editable) and `pip check`, which fails the set-up if the lock missed a dependency.
mep_pip_rest() {
  local streams="${MEP_PIP_STREAMS:-3}" dir pids=() rc=0 i
  dir="$(mktemp -d)"
  "$PY" - "$ROOT/constraints.txt" "$dir" "$streams" <<'EOF2'
import importlib.metadata as md, re, sys
lock, out, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
norm = lambda s: re.sub(r"[-_.]+", "-", s).lower()
have = {norm(d.metadata["Name"]): d.version for d in md.distributions() if d.metadata["Name"]}
todo = []
for line in open(lock, encoding="utf-8"):
    line = line.split("#")[0].strip()
    if "==" in line:
        name, version = (x.strip() for x in line.split("==", 1))
        if have.get(norm(name)) != version:
            todo.append(line)
for i in range(n):
    open(f"{out}/{i}.txt", "w").write("\n".join(todo[i::n]) + "\n")
EOF2
  for ((i = 0; i < streams; i++)); do
    mep_pip --no-deps -r "$dir/$i.txt" > "$dir/$i.log" 2>&1 &
    pids+=($!)
  done
  for i in "${!pids[@]}"; do wait "${pids[$i]}" || rc=$?; cat "$dir/$i.log"; done
  rm -rf "$dir"
  [ "$rc" = 0 ] || return "$rc"
  mep_pip --no-deps --no-build-isolation -e "$ROOT" && "$PY" -m pip check
}

mep_setup() {
  local t0=$SECONDS need_pip=0 need_msgs=0 want msgs_pid="" fresh=0
  mkdir -p "$VENV"
  exec 9>"$VENV/.setup.lock"
  if ! flock -n 9; then
    echo "mep_ros: waiting for another set-up of $VENV to finish ..." >&2
    flock 9
  fi
  if [ ! -x "$PY" ]; then
    fresh=1
    echo "=== $(date -u +%FT%TZ) set-up of $VENV from $ROOT" > "$SETUP_LOG"
    echo "mep_ros: setting up $VENV (full log: $SETUP_LOG)" >&2
    mep_phase "virtual environment ($PY_BOOT)" "$PY_BOOT" -m venv "$VENV"
  fi
  want="$(mep_ros_wanted)"
  [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] || need_pip=1
  mep_msgs_current || need_msgs=1
  if [ "$need_pip" = 1 ] || [ "$need_msgs" = 1 ]; then
    if [ "$fresh" = 0 ]; then
      echo "=== $(date -u +%FT%TZ) update of $VENV from $ROOT" >> "$SETUP_LOG"
      echo "mep_ros: updating $VENV (full log: $SETUP_LOG)" >&2
    fi
    if [ "$need_pip" = 1 ]; then
      mep_phase "pip: pip and what the interface build needs" mep_pip --upgrade pip setuptools wheel -r <(mep_build_requirements)
    fi
    if [ "$need_msgs" = 1 ]; then
      mep_msgs_build &  # in parallel with pip's second part (it writes other files of the venv)
      msgs_pid=$!
    fi
    if [ "$need_pip" = 1 ]; then
      if ! mep_phase "pip: mep_ros and the rest (${MEP_PIP_STREAMS:-3} at once)" mep_pip_rest; then
        [ -z "$msgs_pid" ] || wait "$msgs_pid" || true
        exit 2
      fi
      echo "$want" > "$STAMP"
    fi
    if [ -n "$msgs_pid" ]; then
      wait "$msgs_pid" || exit 2
    fi
    echo "mep_ros: set-up done in $(( SECONDS - t0 )) s" >&2
  fi
  flock -u 9
  exec 9>&-
}

if ! { [ -x "$PY" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$(mep_ros_wanted)" ] && mep_msgs_current; }; then
  mep_setup || exit 2
fi
# Byte-compile our own source (up to date: a look at the mtimes). pip compiled the rest at install, and with
# PYTHONDONTWRITEBYTECODE=1 (set on this machine) no process writes a cache, so each node process compiled
# mep_ros anew: 1.5 s of CPU to import the skill server instead of 1.05 s, in each of the suite's hundreds
# of processes.
"$PY" -m compileall -q -j 0 "$ROOT/mep_ros" "$ROOT/mep_msgs_py" > /dev/null 2>&1 || true
# Keep DDS on this machine unless the caller said otherwise; never export the wheels' guard.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE || true
