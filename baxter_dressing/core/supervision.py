# SPDX-License-Identifier: Apache-2.0
"""
The arm's permission to move: fresh word from the watcher of the person and the commander.

An arm driver may move only while both hold:

- the last ``/user/motion`` arrived at most ``timeout`` seconds ago and says ``stopped``
  (vision publishes it as a stream at a fixed rate; a dead vision goes silent);
- the last ``/executive/heartbeat`` arrived at most ``timeout`` seconds ago (the
  executive publishes it at a fixed rate; a dead or hung executive goes silent).

Ages are measured on the driver's own clock, by when each message arrived, never by the
stamp a sender wrote. When permission is lost the driver halts at once and refuses new
trajectories until it is back. Everything here is plain Python so that every driver (the
simulated arm, the ros2_control bridge, a real one) applies the same rule.
"""

STOPPED = 'stopped'
MOTION_STATES = ('stopped', 'moving', 'lost')


class Supervisor:
    """Decides whether the arm may move now, and if not, says why."""

    def __init__(self, timeout=0.15, require_heartbeat=True):
        """``timeout`` in seconds; without ``require_heartbeat`` only the person counts."""
        if not timeout > 0.0:
            raise ValueError(f'supervision timeout must be positive, got {timeout}')
        self.timeout = float(timeout)
        self.require_heartbeat = bool(require_heartbeat)
        self.motion = None
        self.motion_at = None
        self.heartbeat_at = None

    def on_motion(self, now, state):
        """Note a /user/motion message received at ``now``; an unknown state is not stopped."""
        self.motion = state if state in MOTION_STATES else f'unknown ({str(state)[:20]!r})'
        self.motion_at = now

    def on_heartbeat(self, now):
        """Note a heartbeat of the commander received at ``now``."""
        self.heartbeat_at = now

    def reset(self):
        """Forget everything heard (after the clock jumped): no permission until heard again."""
        self.motion = self.motion_at = self.heartbeat_at = None

    def why_not(self, now):
        """Return '' when the arm may move at ``now``, else the reason it may not."""
        if self.motion_at is None:
            return 'no motion state from vision yet'
        age = now - self.motion_at
        if age > self.timeout or age < -self.timeout:
            return f'no motion state from vision for {age:.2f} s (limit {self.timeout:g} s)'
        if self.motion != STOPPED:
            return f'the person is {self.motion}'
        if self.require_heartbeat:
            if self.heartbeat_at is None:
                return 'no heartbeat from the executive yet'
            age = now - self.heartbeat_at
            if age > self.timeout or age < -self.timeout:
                return (f'no heartbeat from the executive for {age:.2f} s '
                        f'(limit {self.timeout:g} s)')
        return ''
