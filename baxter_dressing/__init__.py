# SPDX-License-Identifier: Apache-2.0
"""baxter_dressing: a Baxter arm that helps a person dress, after Klee et al. (2015)."""
