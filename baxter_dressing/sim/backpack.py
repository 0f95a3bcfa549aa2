# SPDX-License-Identifier: Apache-2.0
"""
A backpack's two strap loops, kinematically: the ground truth of a backpack episode.

The robot holds one strap at a time; its loop (radius ``LOOP_RADIUS``) hangs under the
gripper tip, centred ``LOOP_DROP`` below it. A loop is *threaded* once the person's hand of
that side passes into it (the hand within the radius of its centre) while it is held. A
threaded loop cannot leave the arm except back over the hand: it lies on the arm at the
point of the hand-elbow-shoulder line nearest to where the gripper pulls it, and is
dragged up the arm, never through it. When the robot moves on to the other strap (or
releases the garment) a threaded loop stays where it is on the arm: *on the shoulder* when
it lies within ``SHOULDER_REACH`` of the shoulder, else it slides down and off the arm,
*loose*. The backpack is worn when both straps are on their shoulders.

Plain numpy, without pybullet or ROS, so it is tested on its own.
"""

from baxter_dressing.core.body import JOINT_INDEX
import numpy as np

LOOP_RADIUS = 0.10   # m: a strap loop a forearm and hand pass through
LOOP_DROP = 0.15     # m: the loop's centre below the gripper tip
SHOULDER_REACH = 0.10  # m from the shoulder joint: the strap rests on the shoulder
STRAP_STATES = ('waiting', 'held', 'threaded', 'on_shoulder', 'loose')
SIDES = ('right', 'left')  # the order the template puts them on


def _nearest_on_arm(point, hand, elbow, shoulder):
    """Return (t, position): where on hand-elbow-shoulder ``point`` is nearest; t in [0, 2]."""
    best = None
    for offset, (start, end) in enumerate(((hand, elbow), (elbow, shoulder))):
        direction = end - start
        length = float(direction @ direction)
        fraction = 0.0 if length < 1e-12 else float(np.clip(
            (point - start) @ direction / length, 0.0, 1.0))
        position = start + fraction * direction
        distance = float(np.linalg.norm(point - position))
        if best is None or distance < best[0]:
            best = (distance, offset + fraction, position)
    return best[1], best[2]


class Backpack:
    """The two straps and where each is; ``update`` with every new tip and body pose."""

    def __init__(self):
        """Start with the right strap in the gripper, the left one waiting."""
        self.states = {'right': 'held', 'left': 'waiting'}
        self.along = {'right': 0.0, 'left': 0.0}  # 0 hand, 1 elbow, 2 shoulder
        self.loops = {'right': None, 'left': None}
        self.shoulder_distance = {}  # side: m from the loop to the shoulder when let go

    @property
    def active(self):
        """Return the side whose strap the gripper holds now, or None."""
        return next((side for side in SIDES if self.states[side] in ('held', 'threaded')),
                    None)

    def update(self, tip, joints):
        """Move the held strap with the gripper tip (x, y, z) and the person's (15, 3) joints."""
        side = self.active
        if side is None:
            return
        joints = np.asarray(joints, dtype=float)
        hold = np.asarray(tip, dtype=float) - (0.0, 0.0, LOOP_DROP)
        hand, elbow, shoulder = (joints[JOINT_INDEX[f'{side}_{name}']]
                                 for name in ('hand', 'elbow', 'shoulder'))
        if self.states[side] == 'held':
            self.loops[side] = hold
            if np.linalg.norm(hand - hold) < LOOP_RADIUS:
                self.states[side] = 'threaded'
            return
        along, position = _nearest_on_arm(hold, hand, elbow, shoulder)
        # Dragged up the arm, never down past where it already is (it would slip off only
        # over the hand, and the gripper does not pull it that way).
        self.along[side] = max(self.along[side], along)
        self.loops[side] = position

    def let_go(self, joints):
        """Let go of the held strap: it settles on the shoulder or slides off."""
        side = self.active
        if side is None:
            return
        joints = np.asarray(joints, dtype=float)
        if self.states[side] == 'threaded':
            shoulder = joints[JOINT_INDEX[f'{side}_shoulder']]
            distance = float(np.linalg.norm(self.loops[side] - shoulder))
            self.shoulder_distance[side] = distance
            self.states[side] = 'on_shoulder' if distance <= SHOULDER_REACH else 'loose'
        else:
            self.states[side] = 'loose'
        following = SIDES[SIDES.index(side) + 1:] if side in SIDES else ()
        if following and self.states[following[0]] == 'waiting':
            self.states[following[0]] = 'held'

    @property
    def worn(self):
        """Return True when both straps are on their shoulders."""
        return all(self.states[side] == 'on_shoulder' for side in SIDES)
