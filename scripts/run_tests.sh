#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs everything (once) and runs the whole test suite. Extra arguments go to pytest.
set -euo pipefail
export BD_FOR_TESTS=1
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
cd "$BD_ROOT"
exec python -m pytest test "$@"
