# SPDX-License-Identifier: Apache-2.0
"""The paper's algorithms as plain Python and numpy; nothing here imports rclpy."""
