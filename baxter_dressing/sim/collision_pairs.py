# SPDX-License-Identifier: Apache-2.0
"""Which link pairs of a pybullet body to check for self-collision."""

import itertools

from baxter_dressing.robot_model import ADJACENT_HOPS, LINKS_INSIDE_TORSO
import pybullet


def link_names(body, client):
    """Return {link index: link name} of a pybullet body, the base link as -1."""
    names = {-1: pybullet.getBodyInfo(body, physicsClientId=client)[0].decode()}
    for index in range(pybullet.getNumJoints(body, physicsClientId=client)):
        names[index] = pybullet.getJointInfo(body, index, physicsClientId=client)[12].decode()
    return names


def _ancestors(body, client):
    parents = {-1: None}
    for index in range(pybullet.getNumJoints(body, physicsClientId=client)):
        parents[index] = pybullet.getJointInfo(body, index, physicsClientId=client)[16]
    chains = {}
    for link in parents:
        chain, node = [], link
        while node is not None:
            chain.append(node)
            node = parents[node]
        chains[link] = chain
    return chains


def self_collision_pairs(body, client):
    """
    Return the (link a, link b) pairs that may collide and are worth checking.

    Skips links within ADJACENT_HOPS joints of each other, links without collision shapes,
    and the shoulder links that sit inside the torso's envelope box.
    """
    names = link_names(body, client)
    chains = _ancestors(body, client)
    has_shape = {link: bool(pybullet.getCollisionShapeData(body, link, physicsClientId=client))
                 for link in names}
    inside_torso = {link for link, name in names.items()
                    if name.split('_', 1)[-1] in LINKS_INSIDE_TORSO}
    pairs = []
    for a, b in itertools.combinations(sorted(names), 2):
        if not (has_shape[a] and has_shape[b]):
            continue
        common = next(node for node in chains[a] if node in chains[b])
        if chains[a].index(common) + chains[b].index(common) <= ADJACENT_HOPS:
            continue
        if {names[a], names[b]} & {'torso'} and ({a, b} & inside_torso):
            continue
        pairs.append((a, b))
    return pairs
