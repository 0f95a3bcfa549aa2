#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Sourced by the README's two commands: makes .venv with every pinned dependency, once.
# Needs Debian or Ubuntu with Python 3.11+; installs python3-venv with apt if it is missing.
set -euo pipefail

BD_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BD_VENV="${BAXTER_DRESSING_VENV:-$BD_ROOT/.venv}"
BD_PYTHON="${PYTHON:-python3}"

if ! command -v "$BD_PYTHON" >/dev/null 2>&1; then
  echo "bootstrap: $BD_PYTHON not found; install Python 3.11 or newer" >&2
  exit 1
fi
if ! "$BD_PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
  echo "bootstrap: Python 3.11 or newer is needed, $BD_PYTHON is $("$BD_PYTHON" -V)" >&2
  exit 1
fi
if ! "$BD_PYTHON" -c 'import venv, ensurepip' >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    echo "bootstrap: installing python3-venv with apt-get"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv
  else
    echo "bootstrap: Python's venv module is missing: sudo apt-get install python3-venv" >&2
    exit 1
  fi
fi

# Programs the nodes and tests run: espeak-ng (the speech node) and sox (checking WAVs)
# always; Debian's chromium only for the tests (run_tests.sh sets BD_FOR_TESTS=1), which
# drive the caregiver page with it headless.
bd_programs=(espeak-ng:espeak-ng sox:sox)
[ "${BD_FOR_TESTS:-0}" = 1 ] && bd_programs+=(chromium:chromium)
bd_missing=()
for entry in "${bd_programs[@]}"; do
  command -v "${entry%%:*}" >/dev/null 2>&1 || bd_missing+=("${entry##*:}")
done
if [ "${#bd_missing[@]}" -gt 0 ]; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    echo "bootstrap: installing ${bd_missing[*]} with apt-get"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
      --no-install-recommends "${bd_missing[@]}"
  else
    echo "bootstrap: missing ${bd_missing[*]}: sudo apt-get install ${bd_missing[*]}" >&2
    exit 1
  fi
fi

stamp="$BD_VENV/.baxter_dressing-installed"
want="$(cat "$BD_ROOT/requirements.txt" "$BD_ROOT/constraints.txt" "$BD_ROOT/setup.py" \
  | sha256sum | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "bootstrap: installing dependencies into $BD_VENV (a few minutes the first time)"
  [ -x "$BD_VENV/bin/python" ] || "$BD_PYTHON" -m venv "$BD_VENV"
  log="$BD_VENV/install.log"
  pip_install() {
    if ! "$BD_VENV/bin/python" -m pip install -q --disable-pip-version-check "$@" >"$log" 2>&1
    then
      grep -v "^WARNING: Location 'file:" "$log" >&2
      echo "bootstrap: pip install $* failed (full log: $log)" >&2
      exit 1
    fi
  }
  pip_install -r "$BD_ROOT/requirements.txt" -c "$BD_ROOT/constraints.txt"
  # Python 3.12+ venvs come without setuptools, which the editable install needs.
  "$BD_VENV/bin/python" -c 'import setuptools' 2>/dev/null || pip_install 'setuptools<80'
  pip_install --no-deps --no-build-isolation -e "$BD_ROOT"
  if ! (cd / && "$BD_VENV/bin/python" -c \
      'import rclpy, ompl, pybullet, yourdfpy, baxter_dressing.core.executive' >"$log" 2>&1)
  then
    grep -v leaked "$log" >&2
    echo "bootstrap: the installed environment cannot import its dependencies" >&2
    exit 1
  fi
  echo "$want" > "$stamp"
fi

# The planner's compiled checks (numba, the spheres backend) are compiled here when their
# sources change, and cached beside them: otherwise the first planner to start after a change
# spends about 10 s compiling them.
compiled="$BD_VENV/.baxter_dressing-compiled"
want="$(cat "$BD_ROOT"/baxter_dressing/planning/*.py | sha256sum | cut -d' ' -f1)"
if [ ! -f "$compiled" ] || [ "$(cat "$compiled")" != "$want" ]; then
  echo "bootstrap: compiling the planner's collision checks (about 10 s the first time)"
  # numba's cache does not notice a change in a function inlined from another module.
  find "$BD_ROOT/baxter_dressing/planning" -name '*.nb[ic]' -delete 2>/dev/null || true
  if (cd / && AMENT_PREFIX_PATH="$BD_VENV" "$BD_VENV/bin/python" -c \
      'import baxter_dressing.planning.scene as s, baxter_dressing.resources as r
s.PlanningScene(r.urdf_path(), collision_backend="spheres").close()' \
      >"$BD_VENV/compile.log" 2>&1); then
    echo "$want" > "$compiled"
  else
    echo "bootstrap: the planner's checks were not compiled now (see $BD_VENV/compile.log);" \
      "the first planner to start compiles them" >&2
  fi
fi

# setup.cfg installs the package's executables into lib/baxter_dressing, where ros2 run looks
# for them; the command-line tools also go on the venv's PATH, for `source .venv/bin/activate`.
for tool in "$BD_VENV"/lib/baxter_dressing/dressing_*; do
  [ -e "$tool" ] && ln -sfn "../lib/baxter_dressing/${tool##*/}" "$BD_VENV/bin/${tool##*/}"
done
export PATH="$BD_VENV/bin:$PATH"
# ament_index lookups (share/baxter_dressing) need the environment's prefix.
export AMENT_PREFIX_PATH="$BD_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
