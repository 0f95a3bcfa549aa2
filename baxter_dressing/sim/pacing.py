# SPDX-License-Identifier: Apache-2.0
"""
How far a simulated world may advance its clock in one tick, so that no node falls behind.

The world (arm_sim) owns /clock. Every other node says how far its own clock has come on
/dressing/alive. Supervision everywhere judges streams by their arrival on the receiver's
clock: a sender whose clock falls behind the world's by L seconds within one of its
periods looks silent for that period plus L. So the world must never run more than
``lead`` simulated seconds ahead of the slowest live node, and ``lead`` plus a stream's
period must stay below every supervision timeout.

``ClockPacer.advance`` gives each tick the whole of what the wall time asks for (times the
real-time factor, at most ``max_step``; what a late tick's step could not hold is carried
to the next, at most one step of it, so the factor is kept while the CPU allows it) when
the slowest node lets it, only the part of it that keeps the lead when it does not, and
nothing while the slowest node is at the bound (what it could not have is carried too, at
most a step: the world ticks again when that node catches up); a node that has been the bound for
``patience`` wall seconds is stepped past once (it is hung, not slow, and has its own
supervision), and a node not heard for ``patience`` wall seconds is no longer waited for.
It is plain Python, tested without ROS.
"""


class ClockPacer:
    """The world's clock advance a tick, bounded by the slowest live node's clock."""

    def __init__(self, real_time_factor, max_step, lead, patience):
        """
        Pace a world at ``real_time_factor`` with ticks of at most ``max_step`` sim s.

        ``lead``: the most simulated seconds the world runs ahead of a live node's clock;
        ``patience``: wall seconds after which a silent node is not waited for, and the
        longest the world waits for one that is heard but does not catch up.
        """
        if min(real_time_factor, max_step, lead) <= 0.0 or patience < 0.0:
            raise ValueError('real_time_factor, max_step and lead must be positive and '
                             'patience at least 0')
        self.real_time_factor = float(real_time_factor)
        self.max_step = float(max_step)
        self.lead = float(lead)
        self.patience = float(patience)
        self.peers = {}  # node name -> (its clock when it last said so, wall time heard)
        self.blocked_since = None  # wall time since which the world has not advanced
        self.owed = 0.0  # sim seconds a late tick asked for beyond max_step, carried over
        self.waited = 0.0  # wall seconds the world did not advance as asked
        self.waited_for = {}  # node name -> wall seconds the world waited while it was behind

    def heard(self, name, clock, wall):
        """Note that node ``name`` said its clock was at ``clock`` (sim s) at ``wall``."""
        previous = self.peers.get(name)
        # Messages may arrive out of order: a node's clock never goes back here.
        if previous is not None and previous[0] > clock:
            clock = previous[0]
        self.peers[name] = (float(clock), float(wall))

    def live_clocks(self, wall):
        """Return {name: clock} of the nodes heard within ``patience`` of ``wall``."""
        # The others are forgotten: a flood of names on /dressing/alive does not pile up.
        self.peers = {name: (clock, heard) for name, (clock, heard) in self.peers.items()
                      if wall - heard < self.patience}
        return {name: clock for name, (clock, _) in self.peers.items()}

    def advance(self, world_time, elapsed, wall):
        """
        Return the simulated seconds the world may advance now (0: it waits this tick).

        ``world_time``: the world's clock (sim s); ``elapsed``: wall seconds since the last
        tick; ``wall``: the wall time now.
        """
        asked = max(elapsed, 0.0) * self.real_time_factor + self.owed
        wanted = min(self.max_step, asked)
        self.owed = 0.0
        if wanted <= 0.0:
            return 0.0
        clocks = self.live_clocks(wall)
        limit = min(clocks.values()) + self.lead if clocks else float('inf')
        allowed = min(wanted, max(limit - world_time, 0.0))
        if allowed > 0.0:
            self.blocked_since = None
        elif self.blocked_since is None:
            self.blocked_since = wall
        elif wall - self.blocked_since >= self.patience:
            self.blocked_since = None
            allowed = wanted  # heard, but not catching up: hung, not slow
        if allowed >= wanted:
            self.owed = min(asked - wanted, self.max_step)
        else:
            # Owed to the next tick, which the world runs as soon as the slowest node says
            # it has caught up (arm_sim's on_alive): it loses that node's lag, not a tick.
            self.owed = min(asked - allowed, self.max_step)
            lost = elapsed * (1.0 - allowed / wanted)
            self.waited += lost
            for name, clock in clocks.items():
                if clock + self.lead < world_time + wanted:
                    self.waited_for[name] = self.waited_for.get(name, 0.0) + lost
        return allowed

    def waited_for_each(self):
        """Return 'node 1.2 s, ...': how long the world waited while each node was behind."""
        ranked = sorted(self.waited_for.items(), key=lambda item: -item[1])
        return ', '.join(f'{name} {seconds:.1f} s' for name, seconds in ranked) or 'none'
