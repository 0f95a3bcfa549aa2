# SPDX-License-Identifier: Apache-2.0
"""RateLimitedLog: any mix of severities on one logger, as the nodes use it."""

from baxter_dressing.nodes.common import RateLimitedLog
import rclpy.logging


def test_one_logger_takes_warnings_errors_and_information_in_any_order():
    """Log at every severity through one logger: rclpy refuses a call site changing it."""
    logger = rclpy.logging.get_logger('test_rate_limited_log')
    complaints, failures = RateLimitedLog(logger, period=0.0), RateLimitedLog(logger, 0.0)
    for _ in range(3):
        complaints.warn('a', 'a warning')
        failures.error('b', 'an error')
        complaints.warn('c', 'some information', 'info')
        complaints.error('d', 'another error')


def test_repeats_within_the_period_are_counted_not_logged():
    """Within the period a key is logged once; the next line says how many were held back."""
    lines = []

    class Recorder:
        def warning(self, text):
            lines.append(text)

    log = RateLimitedLog(Recorder(), period=3600.0)
    for _ in range(5):
        log.warn('same', 'the same complaint')
    assert lines == ['the same complaint']
    log._last['same'] = -1e9
    log.warn('same', 'the same complaint')
    assert lines[-1] == 'the same complaint (4 more like this suppressed)'
