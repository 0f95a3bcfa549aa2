# SPDX-License-Identifier: Apache-2.0
"""Thin rclpy nodes: parameters, topics, services and message conversions only."""
