# SPDX-License-Identifier: Apache-2.0
"""A person who misunderstands a request: nothing false is learned, it is said differently."""

from baxter_dressing.core.actions import misunderstanding, MotionRequest
from baxter_dressing.core.executive import AskUser, Executive
from helpers import person_parts
from test_executive import FakeWorld


class Misunderstands(FakeWorld):
    """The first request is carried out the other way (or with an arm); then as asked."""

    def __init__(self, *args, how='wrong_way', **kwargs):
        """Misunderstand once, ``how``."""
        super().__init__(*args, **kwargs)
        self.how = how
        self.misunderstood = False

    def _obey(self, request):
        if self.misunderstood:
            return super()._obey(request)
        self.misunderstood = True
        if self.how == 'wrong_way':
            self.x -= request.displacement() if request.dimension == 'x' else 0.0
            self.y -= request.displacement() if request.dimension == 'y' else 0.0
        else:  # moved an arm instead: nothing of the body moves
            self.arm_moved = True

    def parts(self):
        """Return the body parts, with the right arm pushed forward if it moved instead."""
        parts = super().parts()
        if getattr(self, 'arm_moved', False):
            from baxter_dressing.core.poses import Pose
            arm = parts['right_arm']
            parts['right_arm'] = Pose((arm.position[0] - 0.2, *arm.position[1:]),
                                      arm.orientation)
        return parts


def test_the_other_way_is_a_misunderstanding_not_a_limit():
    """A person 0.3 m back when asked 0.3 m closer: no constraint, asked again in plain words."""
    start = person_parts(1.5, 0.0)
    back = person_parts(1.8, 0.0)
    request = MotionRequest('forwards', 'torso', 0.3)
    assert 'other way' in misunderstanding(request, start, back, 0.04)
    assert misunderstanding(request, start, person_parts(1.45, 0.0), 0.04) == ''  # short
    assert misunderstanding(request, start, start, 0.04) == ''  # blocked: a limitation


def test_an_episode_with_a_wrong_way_move_learns_nothing_and_succeeds():
    """Algorithm 1 goes on; the next request is said differently; nothing is learned."""
    world = Misunderstands(1.5, 0.0)
    executive = Executive()
    report = world.run(executive)
    assert report.success, report.transcript
    assert executive.constraints == [] and report.constraints_learned == []
    assert any('I was not understood: the person moved the other way' in line
               for line in report.transcript)
    asks = [command.request.text for command in world.log if isinstance(command, AskUser)]
    assert asks[1].startswith('Let me say it differently. Please come')


def test_an_arm_moved_instead_of_the_body_is_a_misunderstanding():
    """Asked to come closer, the person only reached out: no limit learned."""
    world = Misunderstands(1.5, 0.0, how='wrong_part')
    executive = Executive()
    report = world.run(executive)
    assert report.success, report.transcript
    assert executive.constraints == []
    assert any('moved the right arm instead' in line for line in report.transcript)
