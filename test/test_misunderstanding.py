# SPDX-License-Identifier: Apache-2.0
"""A person who misunderstands a request: nothing false is learned, it is said differently."""

from baxter_dressing.core.actions import how_missed, misunderstanding, MotionRequest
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


def test_how_a_request_was_missed_is_said_with_the_numbers():
    """Short of it, past it or off to the side: how far the part asked for went."""
    start = person_parts(1.5, 0.0)
    closer = MotionRequest('forwards', 'torso', 0.3)
    misses = {'torso': {'x': 0.1}}
    assert how_missed(closer, start, person_parts(1.3, 0.0), misses) == (
        'short', 'the torso went 0.20 of 0.30 m')
    misses = {'torso': {'x': -0.1}}
    assert how_missed(closer, start, person_parts(1.1, 0.0), misses) == (
        'past', 'the torso went 0.40 of 0.30 m')
    misses = {'torso': {'y': 0.08}, 'head': {'y': 0.09}}
    assert how_missed(closer, start, person_parts(1.2, 0.09), misses) == (
        'off', 'the torso went 0.30 of 0.30 m; the head is 0.09 m off in y')
    turn = MotionRequest('turn_left', 'torso', 30.0)
    how, words = how_missed(turn, start, start, {'torso': {'qz': 0.2}})
    assert (how, words) == ('short', 'the torso turned 0 of 30 degrees')


class Overshoots(FakeWorld):
    """The first request is carried out half as far again; then as asked."""

    def _obey(self, request):
        factor, self.overshot = (1.0 if getattr(self, 'overshot', False) else 1.5), True
        if request.dimension == 'x':
            self.x += factor * request.displacement()


def test_a_step_too_far_is_said_so_and_teaches_no_limit():
    """A person who went past where asked is not said to have stopped short."""
    world = Overshoots(1.6, 0.0)
    executive = Executive()
    report = world.run(executive)
    missed = [line for line in report.transcript if 'where I asked' in line]
    assert missed and missed[0].startswith('The person went past where I asked (the torso '
                                           'went'), report.transcript
    assert not any(e.kind == 'shortfall' for e in world.evidence), world.evidence
    assert report.failed_requests == 1
