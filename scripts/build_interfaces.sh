# Sourced by setup_env.sh: build the typed interfaces (mep_msgs, rosidl) into $VENV with the
# ros-jazzy-* build wheels and the cmake wheel of the venv, once per change of mep_msgs/.
# Needs a C/C++ compiler and Python's headers; says which one is missing.
MSGS_SRC="$ROOT/mep_msgs"
MSGS_STAMP="$VENV/.mep_msgs_built"
MSGS_WANT="$(cd "$MSGS_SRC" && find . -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.action' -o -name CMakeLists.txt -o -name package.xml \) | LC_ALL=C sort | xargs cat | "$PY" -c 'import hashlib,sys;print(hashlib.sha256(sys.stdin.buffer.read()).hexdigest())')"
if [ ! -f "$MSGS_STAMP" ] || [ "$(cat "$MSGS_STAMP")" != "$MSGS_WANT" ] || ! "$PY" -c 'import mep_msgs.action' 2>/dev/null; then
  missing=""
  [ -x "$VENV/bin/cmake" ] || missing="cmake (pip install cmake into $VENV failed?)"
  command -v "${CC:-cc}" >/dev/null 2>&1 || missing="${missing:+$missing, }a C compiler (cc/gcc: apt-get install build-essential)"
  command -v "${CXX:-c++}" >/dev/null 2>&1 || missing="${missing:+$missing, }a C++ compiler (c++/g++: apt-get install g++)"
  "$PY" -c 'import sysconfig,os,sys;sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"],"Python.h")))' \
    || missing="${missing:+$missing, }Python's headers (Python.h; apt-get install python3-dev)"
  if [ -n "$missing" ]; then
    echo "mep_ros: cannot build the mep_msgs interfaces: missing $missing" >&2
    exit 2
  fi
  echo "mep_ros: building the mep_msgs interfaces into $VENV (about 1-2 min, once) ..." >&2
  MSGS_BUILD="$VENV/.mep_msgs_build"
  MSGS_LOG="$MSGS_BUILD.log"
  rm -rf "$MSGS_BUILD"
  t0=$(date +%s)
  if ! ( export PATH="$VENV/bin:$PATH" CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV"
         unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
         "$VENV/bin/cmake" -S "$MSGS_SRC" -B "$MSGS_BUILD" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
           -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$PY" \
         && "$VENV/bin/cmake" --build "$MSGS_BUILD" -j"$(nproc 2>/dev/null || echo 2)" \
         && "$VENV/bin/cmake" --install "$MSGS_BUILD" ) > "$MSGS_LOG" 2>&1; then
    echo "mep_ros: building mep_msgs failed; the last lines of $MSGS_LOG:" >&2
    tail -n 25 "$MSGS_LOG" >&2
    exit 2
  fi
  "$PY" -c 'import mep_msgs.action' || { echo "mep_ros: mep_msgs was built but does not import (see $MSGS_LOG)" >&2; exit 2; }
  rm -rf "$MSGS_BUILD"
  echo "$MSGS_WANT" > "$MSGS_STAMP"
  echo "mep_ros: mep_msgs built in $(( $(date +%s) - t0 )) s" >&2
fi
