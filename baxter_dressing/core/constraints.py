# SPDX-License-Identifier: Apache-2.0
"""
User constraints c = <b, ineq, conf>: inference, relaxation, confidence, activation.

Klee et al., section 3.5. A constraint says a body part cannot go past a value on one
dimension: ``head.x > 0.9`` means the head stays further than 0.9 m from the robot.

Two kinds of evidence change constraints:

- ``shortfall``: after a request the person stopped short of the expectation along the
  request's axis. A constraint ``b.d > v`` (or ``<``) is inferred at the person's current
  value; an existing constraint on the same part, dimension and direction is moved to the
  new value and counts one more time the person approached it and did not pass (N_s).
- ``passed``: the person is beyond a constraint's boundary, so it was too strict. Its value
  is replaced by the person's current value and it counts a failure (N_f).

Confidence is N_s / (N_s + N_f); a constraint with no counts yet has the configured
initial confidence. For each interaction a constraint is active with probability equal to
its confidence, so less certain constraints get tested and refined.
"""

from dataclasses import dataclass, replace
import math
import re

from baxter_dressing.core.actions import dimension_value, moved_parts, shortfall
from baxter_dressing.core.body import check_body_part
from baxter_dressing.core.geometry import wrap_angle

CONSTRAINT_DIMENSIONS = ('x', 'y', 'z', 'yaw')
RELATIONS = ('>', '<')
EVIDENCE_KINDS = ('shortfall', 'passed')
# Physical bounds: nothing the robot can reach or see lies further from its base.
MAX_COORDINATE = 5.0  # m
MAX_COUNT = 1_000_000
# A user id is a short name, never a path: it keys the database and names export files.
USER_ID_PATTERN = re.compile(r'[A-Za-z0-9][A-Za-z0-9_.-]{0,63}')


def _difference(dimension, value, bound):
    return wrap_angle(value - bound) if dimension == 'yaw' else value - bound


@dataclass(frozen=True)
class Constraint:
    """A limitation: ``body_part.dimension relation value`` with its evidence counts."""

    body_part: str
    dimension: str
    relation: str
    value: float
    n_satisfied: int = 0
    n_failed: int = 0
    initial_confidence: float = 1.0

    def __post_init__(self):
        check_body_part(self.body_part)
        if self.dimension not in CONSTRAINT_DIMENSIONS:
            raise ValueError(f'unknown constraint dimension {self.dimension!r}; expected one '
                             f'of {", ".join(CONSTRAINT_DIMENSIONS)}')
        if self.relation not in RELATIONS:
            raise ValueError(f'relation must be ">" or "<", got {self.relation!r}')
        if not math.isfinite(self.value):
            raise ValueError(f'constraint value must be finite, got {self.value}')
        if self.dimension == 'yaw':
            if abs(self.value) > 2 * math.pi:
                raise ValueError(f'a yaw constraint must be within +-2 pi rad, got '
                                 f'{self.value:g}')
            object.__setattr__(self, 'value', wrap_angle(self.value))
        elif abs(self.value) > MAX_COORDINATE:
            raise ValueError(f'constraint value {self.value:g} m is more than '
                             f'{MAX_COORDINATE:g} m from the base')
        if not (0 <= self.n_satisfied <= MAX_COUNT and 0 <= self.n_failed <= MAX_COUNT):
            raise ValueError(f'evidence counts must be in [0, {MAX_COUNT}]')
        if not 0.0 <= self.initial_confidence <= 1.0:
            raise ValueError('initial confidence must be in [0, 1]')

    @property
    def key(self):
        """Return (body part, dimension, relation): one constraint per key and user."""
        return (self.body_part, self.dimension, self.relation)

    @property
    def confidence(self):
        """N_s / (N_s + N_f), or the initial confidence before any count."""
        total = self.n_satisfied + self.n_failed
        if total == 0:
            return self.initial_confidence
        return self.n_satisfied / total

    def margin(self, value):
        """How far ``value`` is inside the allowed side (negative: past the boundary)."""
        difference = _difference(self.dimension, value, self.value)
        return difference if self.relation == '>' else -difference

    def allows(self, value, slack=0.0):
        """Return True when ``value`` is on the allowed side, or within ``slack`` past it."""
        return self.margin(value) >= -slack

    def allows_pose(self, pose, slack=0.0):
        """Return True when a body-part pose satisfies this constraint."""
        return self.allows(dimension_value(pose, self.dimension), slack)

    def describe(self):
        """Return the inequality as text, e.g. ``head.x > 0.900``."""
        unit = 'rad' if self.dimension == 'yaw' else 'm'
        return f'{self.body_part}.{self.dimension} {self.relation} {self.value:.3f} {unit}'


def parse_constraint(text, n_satisfied=0, n_failed=0, initial_confidence=1.0):
    """Return the Constraint written as text, e.g. ``head.x > 0.9``; raise ValueError."""
    words = text.split()
    if len(words) != 3 or '.' not in words[0]:
        raise ValueError(f'expected "BODY_PART.DIMENSION > VALUE" or "... < VALUE", '
                         f'got {text!r}')
    part, _, dimension = words[0].partition('.')
    try:
        value = float(words[2])
    except ValueError:
        raise ValueError(f'{text!r}: {words[2]!r} is not a number') from None
    return Constraint(part, dimension, words[1], value, n_satisfied, n_failed,
                      initial_confidence)


@dataclass(frozen=True)
class Evidence:
    """One observation about a constraint; see the module docstring for the kinds."""

    kind: str
    body_part: str
    dimension: str
    relation: str
    value: float

    def __post_init__(self):
        if self.kind not in EVIDENCE_KINDS:
            raise ValueError(f'unknown evidence kind {self.kind!r}; expected one of '
                             f'{", ".join(EVIDENCE_KINDS)}')
        Constraint(self.body_part, self.dimension, self.relation, self.value)

    @property
    def key(self):
        """Return the key of the constraint this evidence is about."""
        return (self.body_part, self.dimension, self.relation)


def relation_blocking(request):
    """
    Return the inequality a person who cannot complete ``request`` reveals: '>' or '<'.

    A request that decreases a coordinate (forwards: -x) that the person cannot finish
    means the coordinate stays above where they stopped.
    """
    return '>' if request.sign < 0 else '<'


def evidence_from_verdict(request, start_parts, actual_parts, complied, constraints,
                          shortfall_threshold, relax_margin):
    """
    Return the evidence one answered request gives.

    ``start_parts`` are the body parts when the request was made, ``actual_parts`` where
    the person stopped. When the person did not comply, each moved part that stopped more
    than ``shortfall_threshold`` short along the request's direction gives ``shortfall``
    evidence. Every known constraint that the person is now more than ``relax_margin``
    beyond gives ``passed`` evidence.
    """
    evidence = []
    if not complied:
        relation = relation_blocking(request)
        for part in moved_parts(request.action, request.body_part):
            if shortfall(request, start_parts[part], actual_parts[part]) > shortfall_threshold:
                value = dimension_value(actual_parts[part], request.dimension)
                evidence.append(Evidence('shortfall', part, request.dimension, relation, value))
    blocked = {item.key for item in evidence}
    for constraint in constraints:
        pose = actual_parts.get(constraint.body_part)
        if pose is None or constraint.key in blocked:
            continue
        if not constraint.allows_pose(pose, relax_margin):
            value = dimension_value(pose, constraint.dimension)
            evidence.append(Evidence('passed', constraint.body_part, constraint.dimension,
                                     constraint.relation, value))
    return evidence


def apply_evidence(constraints, evidence, initial_confidence):
    """Return the constraint list after one piece of evidence (the input is not changed)."""
    by_key = {constraint.key: constraint for constraint in constraints}
    existing = by_key.get(evidence.key)
    if evidence.kind == 'shortfall':
        if existing is None:
            by_key[evidence.key] = Constraint(
                evidence.body_part, evidence.dimension, evidence.relation, evidence.value,
                initial_confidence=initial_confidence)
        else:
            by_key[evidence.key] = replace(existing, value=evidence.value,
                                           n_satisfied=min(MAX_COUNT, existing.n_satisfied + 1))
    elif existing is not None:
        by_key[evidence.key] = replace(existing, value=evidence.value,
                                       n_failed=min(MAX_COUNT, existing.n_failed + 1))
    return sorted(by_key.values(), key=lambda constraint: constraint.key)


def active_constraints(constraints, rng):
    """
    Return the constraints active for one interaction: each with probability conf.

    ``rng`` is a ``random.Random`` (seed it for repeatable episodes).
    """
    return [constraint for constraint in constraints if rng.random() < constraint.confidence]


def parts_satisfy(constraints, parts, slack=0.0):
    """Return True when every constraint on a part present in ``parts`` holds."""
    return all(constraint.allows_pose(parts[constraint.body_part], slack)
               for constraint in constraints if constraint.body_part in parts)
