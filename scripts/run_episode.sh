#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs everything (once) and runs one simulated dressing episode; arguments go to
# dressing_episode (--help lists them). Exit status 0 only when the person was dressed.
# Paths in the arguments (--output, --database, --profile FILE) are relative to where it is
# run from, as for any command.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
exec "$BD_VENV/bin/python" -m baxter_dressing.tools.episode "$@"
