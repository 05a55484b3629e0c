#!/usr/bin/env bash
# Install the build-time packages (msgs_config/build-requirements.txt) and the
# lss_msgs interface package (msgs_config/, distribution ros-lss-msgs) into a
# venv that already holds the ROS 2 Jazzy wheels of requirements.txt.
#
#   tools/build_msgs.sh VENV          e.g. tools/build_msgs.sh .venv
#
# Idempotent: a stamp in VENV records a hash of msgs_config/ and the Python
# version; when nothing changed (and lss_msgs imports) it returns in well under
# a second.  The CMake build dir is kept in VENV/.lss_msgs_build, so a rebuild
# after an edit takes about 8 s (a first build about 35 s).
# Set LSS_MSGS_FORCE=1 to rebuild anyway.
set -euo pipefail

venv=${1:?usage: tools/build_msgs.sh VENV}
venv=$(cd "$venv" && pwd)
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
src=$root/msgs_config
py=$venv/bin/python
stamp=$venv/.lss_msgs.stamp
pip=("$py" -m pip --disable-pip-version-check -q)

[[ -x $py ]] || { echo "build_msgs: no python at $py" >&2; exit 1; }

digest=$(
  cd "$src"
  find . \( -name build -o -name __pycache__ \) -prune -o -type f -print0 \
    | LC_ALL=C sort -z | xargs -0 sha256sum
  "$py" -c 'import sys; print(sys.version)'
) 
digest=$(sha256sum <<<"$digest" | cut -d' ' -f1)

if [[ -z ${LSS_MSGS_FORCE:-} && -f $stamp && $(<"$stamp") == "$digest" ]] \
   && "$py" -c 'import lss_msgs.msg, lss_msgs.srv' 2>/dev/null; then
  echo "build_msgs: lss_msgs up to date in $venv"
  exit 0
fi

start=$SECONDS
rm -f "$stamp"
echo "build_msgs: installing the rosidl build tools (msgs_config/build-requirements.txt)"
"${pip[@]}" install -r "$src/build-requirements.txt"
echo "build_msgs: building the interface package lss_msgs with CMake (about 40 s the first time)"
# --no-build-isolation: build against the venv's own ROS wheels (fast, and the
# built CMake exports then point at this venv, not at a deleted build env).
"${pip[@]}" install --no-build-isolation \
  -C build-dir="$venv/.lss_msgs_build" "$src"
"$py" -c 'import lss_msgs.msg, lss_msgs.srv'
echo "$digest" >"$stamp"
echo "build_msgs: installed lss_msgs into $venv in $((SECONDS - start)) s"
