#!/usr/bin/env bash
# Build the railsim_msgs interface package (msg_defs/) with CMake and install it into the venv
# prefix itself, so that the venv's python imports railsim_msgs with no environment setup.
# Idempotent: skipped when msg_defs/ is unchanged since the last build.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$here/.venv}"
build="$here/build/msg_defs"
stamp="$VENV/.railsim-msgs"
want="$(cd "$here" && find msg_defs -type f | sort | xargs sha256sum | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" = "$want" ] && "$VENV/bin/python" -c "import railsim_msgs.msg" 2>/dev/null; then
  exit 0
fi
echo "[setup] building railsim_msgs (msg_defs/) into $VENV"
"$VENV/bin/python" "$here/scripts/fix_ros_cmake.py"
mkdir -p "$build"
export CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV"
CMAKE=cmake
command -v cmake >/dev/null 2>&1 || CMAKE="$VENV/bin/cmake"
"$CMAKE" -S "$here/msg_defs" -B "$build" -DCMAKE_INSTALL_PREFIX="$VENV" \
  -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release > "$build/cmake.log" 2>&1 \
  || { tail -40 "$build/cmake.log"; exit 1; }
"$CMAKE" --build "$build" -j 2 > "$build/build.log" 2>&1 || { tail -40 "$build/build.log"; exit 1; }
"$CMAKE" --install "$build" > "$build/install.log" 2>&1 || { tail -40 "$build/install.log"; exit 1; }
"$VENV/bin/python" -c "import railsim_msgs.msg" 
echo "$want" > "$stamp"
