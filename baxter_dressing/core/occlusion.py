# SPDX-License-Identifier: Apache-2.0
"""
Partial skeletons: joints the camera does not see, held where they were last seen.

The paper's main vision problem was "the robot arms occluded the field of view" (Klee et
al., section 4.1). A tracker reports a joint it does not see with all three coordinates NaN
(core/body.py ``split_tracked``). Vision then works from what is still seen:

- a hidden joint is placed where it was last seen, so the body parts and the occupancy keep
  their shape; one hidden for longer than ``hold`` is reported as stale (its place is old);
- a body part is judged still from its joints that are seen: the head from the neck while
  the hat over it hides the head joint, an arm from its shoulder and elbow while the
  gripper hides the hand. A part none of whose joints is seen is judged on the rest of the
  body (a seated person's head and neck both vanish behind a hat held over them; an arm
  halted in front of the person hides most of one side), while at least ``MIN_SEEN`` joints
  are seen; with less of the body seen it cannot be judged (vision then takes the frame
  as one without a person: lost, and the arm halts);
- a joint never seen since tracking began cannot be placed: the frame is rejected, unless
  it is a knee or a foot (``LEG_JOINTS``) and the floor is known: a tracker in a seated or
  upper-body mode never reports the legs, nor does a camera that cannot see the feet of a
  person close to it. Those are placed from the hips each frame (core/body.py
  ``estimate_legs``: legs standing on the floor, straight down or with the thigh forward as
  far as the hips are low) and reported as estimated.

Why a hidden part is still judged: the robot's own gripper hides the head whenever it
holds the hat over it, and a halted arm keeps hiding it; counting the head as moving then
halted the arm for good, with the person perfectly still. The price: a part that moves on
its own while the rest of the body is still, unseen, is not noticed; the arm then comes on
at its reduced speed (0.25 m/s at the gripper) with the hat first (docs/safety.md).
"""

from dataclasses import dataclass, field

from baxter_dressing.core.body import (
    BODY_PARTS, estimate_legs, JOINT_INDEX, LEG_JOINTS, PART_JOINTS, SKELETON_JOINTS,
    SkeletonError)
import numpy as np

# Joints (of 15) that must be seen for a wholly hidden part to be judged on the rest.
MIN_SEEN = 5


@dataclass
class FilledFrame:
    """One partial frame made whole: the joints, and what was hidden."""

    joints: np.ndarray           # (15, 3): seen joints, and hidden ones where last seen
    tracked: np.ndarray          # (15,) bool
    hidden_joints: tuple = ()    # names of the joints not seen in this frame
    stale_joints: tuple = ()     # of them, the ones hidden for longer than the hold
    unjudged_parts: tuple = ()   # parts whose stillness cannot be judged from this frame
    inferred_parts: tuple = ()   # parts wholly hidden, judged on the rest of the body
    estimated_joints: tuple = ()  # never seen (legs only), placed from the hips
    why: dict = field(default_factory=dict)  # hidden part -> how it is judged, or why not


class OcclusionFiller:
    """Where each joint was last seen and when; fills the hidden joints of a frame."""

    def __init__(self, hold, floor_z=None):
        """
        Create a filler; a joint hidden for longer than ``hold`` s is reported stale.

        ``floor_z``: the floor's height in the frame of the joints, so that legs never seen
        can be estimated; None rejects every frame with a joint never seen.
        """
        if not hold > 0.0:
            raise ValueError('hold must be positive')
        if floor_z is not None and not np.isfinite(floor_z):
            raise ValueError('floor_z must be a finite height or None')
        self.hold = float(hold)
        self.floor_z = None if floor_z is None else float(floor_z)
        self.reset()

    def reset(self):
        """Forget every joint (the person was lost, or the clock jumped)."""
        self.last_seen = np.full((len(SKELETON_JOINTS), 3), np.nan)
        self.seen_at = np.full(len(SKELETON_JOINTS), -np.inf)

    def fill(self, stamp, joints, tracked):
        """
        Return the FilledFrame of ``joints`` (hidden rows NaN) seen at ``stamp``.

        Raises SkeletonError when a hidden joint was never seen (but for the legs, which are
        estimated when the floor is known). Nothing is remembered until ``accept`` is called
        with the result (a frame may still fail later checks).
        """
        joints = np.asarray(joints, dtype=float)
        tracked = np.asarray(tracked, dtype=bool)
        hidden = [SKELETON_JOINTS[i] for i in np.flatnonzero(~tracked)]
        never = [name for name in hidden if not np.isfinite(self.seen_at[JOINT_INDEX[name]])]
        estimable = self.floor_z is not None
        unplaceable = [name for name in never if not (estimable and name in LEG_JOINTS)]
        if unplaceable:
            legs = ' (knees and feet may be: they are estimated)' if estimable else ''
            raise SkeletonError(f'not tracked and not seen since tracking began: '
                                f'{", ".join(unplaceable)}; every joint but the legs must be '
                                f'seen once{legs}')
        filled = np.where(tracked[:, None], joints, self.last_seen)
        if never:
            filled = estimate_legs(filled, never, self.floor_z)
        stale = tuple(name for name in hidden if name not in never
                      and stamp - self.seen_at[JOINT_INDEX[name]] > self.hold)
        seen = int(tracked.sum())
        unjudged, inferred, why = [], [], {}
        for part in BODY_PARTS:
            indices = [JOINT_INDEX[name] for name in PART_JOINTS[part]]
            if tracked[indices].any():
                continue
            if seen >= MIN_SEEN:
                inferred.append(part)
                why[part] = f'none of its joints is seen: judged on the {seen} that are'
            else:
                unjudged.append(part)
                why[part] = (f'none of its joints is seen, and {seen} of 15 joints in all '
                             f'(fewer than {MIN_SEEN})')
        return FilledFrame(filled, tracked, hidden_joints=tuple(hidden), stale_joints=stale,
                           unjudged_parts=tuple(unjudged), inferred_parts=tuple(inferred),
                           estimated_joints=tuple(never), why=why)

    def accept(self, stamp, frame):
        """Remember the seen joints of a frame that passed every check."""
        self.last_seen[frame.tracked] = frame.joints[frame.tracked]
        self.seen_at[frame.tracked] = stamp
