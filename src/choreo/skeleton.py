"""Skeletons and motions as arrays, and forward kinematics vectorized over frames.

Shapes (F frames, J joints):

=====================  ==============  =====================================================
``Skeleton.names``     ``(J,)``        joint names; End Sites are joints too (no channels)
``Skeleton.parents``   ``(J,)`` int    parent index, ``-1`` for the root; ``parents[i] < i``
``Skeleton.offsets``   ``(J, 3)``      rest translation of each joint in its parent's frame
``Motion.rotations``   ``(F, J, 4)``   local rotations, unit quaternions ``(x, y, z, w)``
``Motion.positions``   ``(F, J, 3)``   local translations in the parent's frame; row 0 of
                                       every frame (the root) is its world position
=====================  ==============  =====================================================

Units are whatever the source says (a parsed BVH keeps its file units); the canonical
database is in metres, Y up (see :mod:`choreo.retarget`).  Arrays handed out by
:class:`Skeleton` are read-only.

Forward kinematics: :func:`forward_kinematics` loops over joints, each step vectorized over
frames.  :func:`forward_positions` gives the same world positions with the same arithmetic
(bit for bit) but handles all joints of one tree depth in one step (the canonical skeleton's
25 non-root joints lie at 7 depths), which matters when there are few frames and the per-step cost of
numpy dominates (assembling candidates, :func:`choreo.graph.assemble_positions`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .rotations import qmul, qrot


def _readonly(a: np.ndarray, dtype) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint tree: names ``(J,)``, parents ``(J,)`` (``-1`` = root), offsets ``(J, 3)``."""

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    _index: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.names)
        parents = _readonly(self.parents, np.int64)
        offsets = _readonly(self.offsets, np.float64)
        J = len(names)
        if parents.shape != (J,) or offsets.shape != (J, 3):
            raise ValueError(
                f"skeleton arrays disagree: {J} names, parents {parents.shape}, offsets {offsets.shape}"
            )
        if J == 0:
            raise ValueError("a skeleton needs at least one joint")
        if parents[0] != -1 or np.any(parents[1:] < 0) or np.any(parents >= np.arange(J)):
            raise ValueError("parents must be -1 for joint 0 and parents[i] < i for every other joint")
        if len(set(names)) != J:
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"duplicate joint names: {dup}")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(names)})

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of joint ``name``; ``KeyError`` naming the known joints otherwise."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no joint {name!r} in skeleton (joints: {', '.join(self.names)})") from None

    def children(self, j: int) -> list[int]:
        return [int(c) for c in np.flatnonzero(self.parents == j)]

    @property
    def leaves(self) -> np.ndarray:
        """Boolean ``(J,)``: joints with no children (End Sites in a BVH)."""
        has_child = np.zeros(len(self), bool)
        has_child[self.parents[1:]] = True
        return ~has_child

    def same_as(self, other: "Skeleton", atol: float = 1e-9) -> bool:
        return (
            self.names == other.names
            and np.array_equal(self.parents, other.parents)
            and np.allclose(self.offsets, other.offsets, atol=atol)
        )

    def rest_positions(self) -> np.ndarray:
        """World positions ``(J, 3)`` of the rest pose (all rotations identity, root at origin)."""
        out = np.zeros((len(self), 3))
        for j in range(1, len(self)):
            out[j] = out[self.parents[j]] + self.offsets[j]
        return out


@dataclass(frozen=True, eq=False)
class Motion:
    """Local joint rotations and translations over frames, on a :class:`Skeleton`.

    ``rotations (F, J, 4)`` unit quaternions ``(x, y, z, w)``; ``positions (F, J, 3)`` local
    translations (root: world position); ``fps`` frames per second.
    """

    skeleton: Skeleton
    rotations: np.ndarray
    positions: np.ndarray
    fps: float

    def __post_init__(self) -> None:
        F = self.rotations.shape[0]
        J = len(self.skeleton)
        if self.rotations.shape != (F, J, 4) or self.positions.shape != (F, J, 3):
            raise ValueError(
                f"motion arrays disagree with a {J}-joint skeleton: rotations {self.rotations.shape}, "
                f"positions {self.positions.shape}"
            )
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"fps must be a positive number, got {self.fps}")

    @classmethod
    def from_root(cls, skeleton: Skeleton, rotations: np.ndarray, root_positions: np.ndarray, fps: float):
        """A motion whose only translation channel is the root's ``(F, 3)``."""
        F = rotations.shape[0]
        positions = np.broadcast_to(skeleton.offsets, (F, len(skeleton), 3)).copy()
        positions[:, 0] = root_positions
        return cls(skeleton, rotations, positions, fps)

    @property
    def n_frames(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def root_positions(self) -> np.ndarray:
        """World position of the root joint ``(F, 3)``."""
        return self.positions[:, 0]

    @property
    def duration(self) -> float:
        """Seconds covered by the frames: ``n_frames / fps``."""
        return self.n_frames / self.fps

    def slice(self, start: int, stop: int) -> "Motion":
        """Frames ``[start, stop)`` as a new motion on the same skeleton."""
        return Motion(self.skeleton, self.rotations[start:stop], self.positions[start:stop], self.fps)

    def global_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics: world rotations ``(F, J, 4)`` and world positions ``(F, J, 3)``."""
        return forward_kinematics(self.skeleton.parents, self.rotations, self.positions)

    def global_positions(self) -> np.ndarray:
        """World joint positions ``(F, J, 3)``."""
        return self.global_transforms()[1]


def forward_kinematics(
    parents: np.ndarray, rotations: np.ndarray, positions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World rotations ``(F, J, 4)`` and positions ``(F, J, 3)`` from local ones.

    One loop over joints (``parents[i] < i`` guarantees a parent is done before its
    children); every step is vectorized over all frames.
    """
    F, J = rotations.shape[:2]
    grot = np.empty((F, J, 4))
    gpos = np.empty((F, J, 3))
    grot[:, 0] = rotations[:, 0]
    gpos[:, 0] = positions[:, 0]
    for j in range(1, J):
        p = parents[j]
        gpos[:, j] = gpos[:, p] + qrot(grot[:, p], positions[:, j])
        grot[:, j] = qmul(grot[:, p], rotations[:, j])
    return grot, gpos


def depth_levels(parents: np.ndarray) -> tuple[np.ndarray, ...]:
    """Joints ``(k,)`` of each tree depth 1, 2, ... (the root, depth 0, is left out)."""
    parents = np.asarray(parents)
    depth = np.zeros(len(parents), np.int64)
    for j in range(1, len(parents)):
        depth[j] = depth[parents[j]] + 1
    return tuple(np.flatnonzero(depth == d) for d in range(1, int(depth.max(initial=0)) + 1))


def forward_positions(parents: np.ndarray, rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """World positions ``(F, J, 3)`` from local rotations ``(F, J, 4)`` and translations ``(F, J, 3)``.

    Equal bit for bit to ``forward_kinematics(parents, rotations, positions)[1]``: per joint the
    same products and sums as :func:`~choreo.rotations.qrot` and :func:`~choreo.rotations.qmul`,
    in one compiled loop over frames and joints (:func:`choreo.kernels.forward_positions`), the
    joints one tree depth at a time (:func:`depth_levels`); world rotations of joints without
    children are not needed and not computed.
    """
    from . import kernels  # here: reading a BVH file (the CLI's start-up) needs no compiler

    parents = np.array(parents, np.int64)  # a writable copy: one compiled signature for all callers
    has_child = np.zeros(len(parents), bool)
    has_child[parents[1:]] = True
    order = np.concatenate([np.zeros(0, np.int64)] + list(depth_levels(parents)))
    return kernels.forward_positions(order, parents, has_child, np.ascontiguousarray(rotations, dtype=float),
                                     np.ascontiguousarray(positions, dtype=float))
