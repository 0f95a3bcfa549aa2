# SPDX-License-Identifier: Apache-2.0
"""Motion planning for the arm: the scene, RRT-Connect, the reachability map."""
