# Sourced by setup_env.sh: how the typed interfaces (mep_msgs, rosidl) are built into $VENV, once per change of
# mep_msgs/, with the ros-jazzy-* build wheels and the venv's cmake wheel. Only what rclpy uses is generated
# (MEP_MSGS_PYTHON_ONLY: C, the C type supports and Python; colcon builds every generator, C++ too), compiled
# with one job per core. Needs a C/C++ compiler and Python's headers; says which one is missing.
# A build is kept in a cache (${XDG_CACHE_HOME:-~/.cache}/mep_ros/mep_msgs/<key>.tar.gz, the key a hash of
# mep_msgs/, constraints.txt, this file, the Python version and the machine), so a later set-up of any clone
# with the same inputs unpacks it in seconds instead of compiling; MEP_MSGS_NO_CACHE=1 always compiles.
MSGS_SRC="$ROOT/mep_msgs"
MSGS_CACHE="${XDG_CACHE_HOME:-$HOME/.cache}/mep_ros/mep_msgs"
MSGS_STAMP="$VENV/.mep_msgs_built"
MSGS_LOG="$VENV/mep_msgs_build.log"

mep_msgs_wanted() {
  (cd "$MSGS_SRC" && find . -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.action' -o -name CMakeLists.txt -o -name package.xml \) | LC_ALL=C sort | xargs cat) \
    | "$PY" -c 'import hashlib,sys;print(hashlib.sha256(sys.stdin.buffer.read()).hexdigest())'
}

# Whether the built interfaces are those of mep_msgs/ and import.
mep_msgs_current() {
  [ -f "$MSGS_STAMP" ] && [ "$(cat "$MSGS_STAMP")" = "$(mep_msgs_wanted)" ] && "$PY" -c 'import mep_msgs.action' 2>/dev/null
}

mep_msgs_compile() {
  local build="$1" jobs="$2"
  export PATH="$VENV/bin:$PATH" CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV"
  unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
  rm -rf "$build"
  "$VENV/bin/cmake" -S "$MSGS_SRC" -B "$build" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
    -DMEP_MSGS_PYTHON_ONLY=ON -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$PY" \
    && "$VENV/bin/cmake" --build "$build" -j"$jobs" \
    && "$VENV/bin/cmake" --install "$build" \
    && "$PY" -c 'import mep_msgs.action'
}

# The cache key: everything the installed interface files depend on.
mep_msgs_cache_key() {
  { mep_msgs_wanted; cat "$ROOT/constraints.txt" "$ROOT/scripts/build_interfaces.sh"
    "$PY" -c 'import platform,sys;print(sys.version, platform.machine(), platform.libc_ver())'; } \
    | "$PY" -c 'import hashlib,sys;print(hashlib.sha256(sys.stdin.buffer.read()).hexdigest()[:24])'
}

# Keep the files a build installed ($1/install_manifest.txt) as the cache entry $2 (written atomically).
mep_msgs_cache_save() {
  local manifest="$1/install_manifest.txt" entry="$2" tmp
  [ -f "$manifest" ] || return 0
  mkdir -p "$MSGS_CACHE" || return 0
  tmp="$(mktemp "$MSGS_CACHE/.entry.XXXXXX")" || return 0
  if grep -v '/__pycache__/' "$manifest" | sed "s|^$VENV/||" | LC_ALL=C sort \
      | { printf '%s\n' "$VENV" > "$VENV/.mep_msgs_prefix"; echo .mep_msgs_prefix; cat; } \
      | tar -C "$VENV" -czf "$tmp" -T - 2>/dev/null; then
    mv -f "$tmp" "$entry"
  else
    rm -f "$tmp"
  fi
}

# Unpack the cache entry $1 into $VENV: paths of the venv that built it become this venv's; bytecode is
# compiled anew; then the interfaces must import. Returns non-zero (and leaves a build to happen) otherwise.
mep_msgs_cache_restore() {
  local entry="$1" old
  [ -f "$entry" ] || return 1
  tar -C "$VENV" -xzf "$entry" || return 1
  old="$(cat "$VENV/.mep_msgs_prefix" 2>/dev/null)" || return 1
  if [ -n "$old" ] && [ "$old" != "$VENV" ]; then
    tar -tzf "$entry" | (cd "$VENV" && xargs -r grep -lIF -- "$old" 2>/dev/null) \
      | (cd "$VENV" && xargs -r sed -i "s|$old|$VENV|g")
  fi
  "$PY" -m compileall -q "$VENV/lib/python"*/site-packages/mep_msgs >/dev/null 2>&1 || true
  "$PY" -c 'import mep_msgs.action, mep_msgs.msg, mep_msgs.srv' 2>/dev/null
}

mep_msgs_build() {
  local missing="" want t0=$SECONDS rc=0 jobs build="$VENV/.mep_msgs_build_c" entry=""
  want="$(mep_msgs_wanted)"
  if [ "${MEP_MSGS_NO_CACHE:-0}" != 1 ]; then
    entry="$MSGS_CACHE/$(mep_msgs_cache_key).tar.gz"
    if mep_msgs_cache_restore "$entry" >> "$MSGS_LOG" 2>&1; then
      echo "$want" > "$MSGS_STAMP"
      printf 'mep_ros:   %-46s %4d s\n' "mep_msgs interfaces (from the build cache)" $(( SECONDS - t0 )) >&2
      return 0
    fi
  fi
  [ -x "$VENV/bin/cmake" ] || missing="cmake (pip install cmake into $VENV failed?)"
  command -v "${CC:-cc}" >/dev/null 2>&1 || missing="${missing:+$missing, }a C compiler (cc/gcc: apt-get install build-essential)"
  command -v "${CXX:-c++}" >/dev/null 2>&1 || missing="${missing:+$missing, }a C++ compiler (c++/g++: apt-get install g++)"
  "$PY" -c 'import sysconfig,os,sys;sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"],"Python.h")))' \
    || missing="${missing:+$missing, }Python's headers (Python.h; apt-get install python3-dev)"
  if [ -n "$missing" ]; then
    echo "mep_ros: cannot build the mep_msgs interfaces: missing $missing" >&2
    return 2
  fi
  jobs="$(nproc 2>/dev/null || echo 2)"
  ( mep_msgs_compile "$build" "$jobs" ) > "$MSGS_LOG" 2>&1 || rc=$?
  if [ "$rc" != 0 ]; then
    echo "mep_ros: building mep_msgs failed (exit $rc); the last lines of $MSGS_LOG (the full log):" >&2
    tail -n 20 "$MSGS_LOG" | sed 's/^/  | /' >&2
    return 2
  fi
  [ -z "$entry" ] || mep_msgs_cache_save "$build" "$entry"
  rm -rf "$build"
  echo "$want" > "$MSGS_STAMP"
  printf 'mep_ros:   %-46s %4d s\n' "mep_msgs interfaces (C and Python, $jobs jobs)" $(( SECONDS - t0 )) >&2
}
