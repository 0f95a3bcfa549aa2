# SPDX-License-Identifier: Apache-2.0
"""The simulated hat's size: one place for arm_world's body and the Kinect's occlusion."""

HAT_RADIUS = 0.085  # m: the rim's radius
HAT_HEIGHT = 0.08   # m: from the rim to the crown
