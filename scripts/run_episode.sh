#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs everything (once) and runs one simulated dressing episode; arguments go to
# dressing_episode (--help lists them). Exit status 0 only when the person was dressed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
cd "$BD_ROOT"
exec python -m baxter_dressing.tools.episode "$@"
