# SPDX-License-Identifier: Apache-2.0
"""
Watching one expectation until the person next stops (Klee et al., section 3.1).

When the robot asks the person to move, vision receives the expectation and waits. If the
person starts moving, vision waits until they stop and then calls verify_expectation. If
they are already where they were asked to be and still, that is compliance too. If they do
not start moving within ``respond_within`` seconds, or do not stop before ``timeout``,
the verdict is ``timeout`` (no response: nothing is learned from it).

Only motion that begins after the request counts as a response: frames captured before the
watch began are ignored (a lagging stream delivers them late), and a person who is moving,
lost or just seen again when it begins is watched from their next stop. Without that, the
end of an earlier motion read as a response, and a person who had not yet started was
judged to have stopped short (a false limitation learned).
"""

from baxter_dressing.core.actions import Expectation, verify_expectation
from baxter_dressing.core.motion import LOST, MOVING, STOPPED
from baxter_dressing.core.poses import PoseGoal
from baxter_dressing.core.records import VerdictRecord


class ExpectationWatcher:
    """One pending expectation; feed it motion updates and time, get at most one verdict."""

    def __init__(self, record, now, state=STOPPED):
        """
        Start watching an ExpectationRecord received at ``now`` (seconds).

        ``state`` is the person's motion state at that moment: any other than stopped is a
        motion that began before the request, not an answer to it.
        """
        self.record = record
        self.started = now
        self.expectations = [Expectation(item['body_part'],
                                         PoseGoal(item['pose'], tuple(item['tolerance'])))
                             for item in record.expected]
        self.seen_moving = False
        self.until_stopped = state != STOPPED  # motion seen now is not a response
        self.verdict = None

    def _decide(self, now, parts):
        result = verify_expectation(self.expectations, parts)
        self.verdict = VerdictRecord(
            self.record.id, 'complied' if result.complied else 'missed', dict(parts),
            result.misses, now,
            '' if result.complied else 'stopped away from the expected pose')
        return self.verdict

    def update(self, now, state, parts):
        """Feed the motion state and body parts of one frame; return a verdict or None."""
        if self.verdict is not None or now < self.started:
            return None
        if state == LOST:
            # Seen again after being lost, the person is "moving" until gamma of stillness:
            # that is not a response to the request.
            self.until_stopped = True
            return None
        if state == MOVING:
            self.seen_moving = self.seen_moving or not self.until_stopped
            return None
        if state != STOPPED:
            return None
        self.until_stopped = False
        if self.seen_moving:
            return self._decide(now, parts)
        if verify_expectation(self.expectations, parts).complied:
            return self._decide(now, parts)
        return None

    def check_time(self, now, parts=None):
        """Return a timeout verdict once the person took too long, else None."""
        if self.verdict is not None:
            return None
        waited = now - self.started
        if not self.seen_moving and waited > self.record.respond_within:
            detail = f'the person did not start moving within {self.record.respond_within:g} s'
        elif waited > self.record.timeout:
            detail = f'the person did not stop within {self.record.timeout:g} s'
        else:
            return None
        self.verdict = VerdictRecord(self.record.id, 'timeout', dict(parts or {}), {}, now,
                                     detail)
        return self.verdict
