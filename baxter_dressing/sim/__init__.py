# SPDX-License-Identifier: Apache-2.0
"""Stand-ins for the world: the simulated person and Kinect, the pybullet Baxter."""
