"""Forward kinematics (choreo.skeleton): the depth-at-a-time variant against the joint loop."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from choreo.retarget import CANONICAL
from choreo.skeleton import depth_levels, forward_kinematics, forward_positions


def test_depth_levels_cover_every_joint_below_its_parent():
    levels = depth_levels(CANONICAL.parents)
    joints = np.concatenate(levels)
    assert sorted(joints.tolist()) == list(range(1, len(CANONICAL)))
    depth = {0: 0}
    for d, js in enumerate(levels, start=1):
        for j in js:
            assert depth[int(CANONICAL.parents[j])] == d - 1
            depth[int(j)] = d


def test_forward_positions_equal_forward_kinematics_bit_for_bit():
    rng = np.random.default_rng(0)
    F, J = 37, len(CANONICAL)
    rot = Rotation.random(F * J, random_state=1).as_quat().reshape(F, J, 4)
    pos = np.broadcast_to(CANONICAL.offsets, (F, J, 3)).copy()
    pos[:, 0] = rng.normal(size=(F, 3))
    pos[:, 5] += rng.normal(size=(F, 3))  # a joint with its own translation channel
    np.testing.assert_array_equal(forward_positions(CANONICAL.parents, rot, pos),
                                  forward_kinematics(CANONICAL.parents, rot, pos)[1])
    # another tree: a chain and a fan, parents not in depth order
    parents = np.array([-1, 0, 0, 1, 3, 2, 0, 4, 4])
    rot = Rotation.random(F * len(parents), random_state=2).as_quat().reshape(F, len(parents), 4)
    pos = rng.normal(size=(F, len(parents), 3))
    np.testing.assert_array_equal(forward_positions(parents, rot, pos), forward_kinematics(parents, rot, pos)[1])
    # a single joint
    np.testing.assert_array_equal(forward_positions(np.array([-1]), rot[:, :1], pos[:, :1]), pos[:, :1])
