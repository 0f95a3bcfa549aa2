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
judged to have stopped short (a false limitation learned). For the same reason a stir that
leaves every expected part within MIN_RESPONSE_MOTION of where it was when the watch began
is not a response either: a single frame judged not still holds the person "moving" for
gamma, and a request sent the moment the last one was met had them "stop short" of it
having not yet moved at all (seen in CI: "the torso went 0.01 of 0.20 m").
"""

import math


from baxter_dressing.core.actions import Expectation, verify_expectation
from baxter_dressing.core.motion import LOST, MOVING, STOPPED
from baxter_dressing.core.poses import PoseGoal
from baxter_dressing.core.records import VerdictRecord

MIN_RESPONSE_MOTION = 0.03  # m an expected part must move for a stop away from it to count


def _positions(parts):
    """Return {body part: position} of a frame's parts."""
    return {part: tuple(pose.position) for part, pose in (parts or {}).items()}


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
        self.first_positions = None  # where the parts were when the watch (re)began

    def _moved(self, parts):
        """Return the farthest an expected part went since the watch began (m; inf: unknown)."""
        farthest = 0.0
        for expectation in self.expectations:
            part = expectation.body_part
            first = (self.first_positions or {}).get(part)
            if first is None or part not in parts:
                return math.inf
            farthest = max(farthest, math.dist(first, parts[part].position))
        return farthest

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
        if self.first_positions is None and parts and not self.until_stopped:
            self.first_positions = _positions(parts)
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
        if self.until_stopped:  # the motion under way (or the loss) ended
            self.until_stopped = False
            if not self.seen_moving:  # nothing answered yet: watched from here
                self.first_positions = _positions(parts)
        if verify_expectation(self.expectations, parts).complied:
            return self._decide(now, parts)
        if self.seen_moving and self._moved(parts) >= MIN_RESPONSE_MOTION:
            return self._decide(now, parts)
        self.seen_moving = False  # a stir where they stood: still waiting for a response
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
