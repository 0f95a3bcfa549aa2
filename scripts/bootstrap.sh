#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Sourced by the README's commands: makes .venv with every pinned dependency, once.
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

stamp="$BD_VENV/.baxter_dressing-installed"
want="$(cat "$BD_ROOT/requirements.txt" "$BD_ROOT/constraints.txt" "$BD_ROOT/setup.py" \
  | sha256sum | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "bootstrap: installing dependencies into $BD_VENV (a few minutes the first time)"
  [ -x "$BD_VENV/bin/python" ] || "$BD_PYTHON" -m venv "$BD_VENV"
  "$BD_VENV/bin/python" -m pip install -q --disable-pip-version-check \
    -r "$BD_ROOT/requirements.txt" -c "$BD_ROOT/constraints.txt" 2>&1 \
    | grep -v "^WARNING: Location 'file:" || true
  # Python 3.12+ venvs come without setuptools, which the editable install needs.
  "$BD_VENV/bin/python" -c 'import setuptools' 2>/dev/null \
    || "$BD_VENV/bin/python" -m pip install -q --disable-pip-version-check 'setuptools<80'
  "$BD_VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation \
    -e "$BD_ROOT" 2>&1 | grep -v "^WARNING: Location 'file:" || true
  "$BD_VENV/bin/python" -c 'import rclpy, ompl, pybullet, yourdfpy, baxter_dressing' \
    2>&1 | grep -v 'leaked' || true
  "$BD_VENV/bin/python" -c 'import rclpy, ompl, pybullet, yourdfpy, baxter_dressing' \
    >/dev/null 2>&1 || { echo "bootstrap: the install is incomplete" >&2; exit 1; }
  echo "$want" > "$stamp"
fi

export PATH="$BD_VENV/bin:$PATH"
# ament_index lookups (share/baxter_dressing) need the environment's prefix.
export AMENT_PREFIX_PATH="$BD_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
