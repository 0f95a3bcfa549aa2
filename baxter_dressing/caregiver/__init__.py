# SPDX-License-Identifier: Apache-2.0
"""The caregiver's web page (aiohttp) and the spoken voice, without rclpy."""
