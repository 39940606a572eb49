"""The ground frame of a character, and 2-D rigid transforms on the floor, as data.

Ground frame
    For every frame, ``(x, z, heading)``: the hips' position projected on the floor (metres,
    world frame, Y up) and the heading about +Y in radians, in ``(-pi, pi]``.  Heading 0 faces
    +Z; positive headings turn from +Z towards +X, which is a right-handed rotation about +Y
    (a pose rotated by ``theta`` about +Y has heading ``theta``).  The facing direction is the
    horizontal direction perpendicular to the hips' left-right axis, pointing forward:
    ``facing = left x up``.  The left-right axis stays horizontal when the character bends
    forward or back, so the heading is steady there; only when it tips towards vertical (lying
    on one side) does the hips' own forward axis take over, smoothly.

Complex numbers
    A floor point ``(x, z)`` is the complex number ``c = z + i x``.  With that choice the facing
    direction of heading ``theta`` is ``exp(i theta)``, a rotation by ``theta`` about +Y is a
    multiplication by ``exp(i theta)``, and headings add when transforms compose.

2-D rigid transforms
    A :class:`Transform2D` ``(r, p)`` holds complex arrays of one shape: a unit rotation ``r``
    and an offset ``p``; it maps ``c -> r c + p``.  ``(r1, p1) o (r2, p2) = (r1 r2, p1 + r1 p2)``
    (apply the right one first).  The transform *of a ground frame* ``(x, z, heading)`` maps the
    character's local floor coordinates (``+Z`` = its forward, ``+X`` = its left) to world
    coordinates: ``r = exp(i heading)``, ``p = z + i x``.  So ``relative(a, b) = a^-1 o b`` is
    ``b`` expressed in ``a``'s local frame -- a clip transform ``T`` (start to end of a clip),
    a connecting path's ``T_ij``, the interpersonal ``T^ar`` (responder in the active
    character's frame) of paper Table 1.  Every function broadcasts over leading shapes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .rotations import qrot

__all__ = [
    "Transform2D", "ground_frames", "ground_frames_of", "from_ground", "to_ground", "identity",
    "compose", "inverse", "relative", "apply_points", "apply_ground", "to_complex", "from_complex",
    "wrap_angle",
]

_X = np.array([1.0, 0.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


class Transform2D(NamedTuple):
    """Rigid floor transforms ``c -> r c + p``: complex arrays ``r`` (unit) and ``p``, one shape."""

    r: np.ndarray
    p: np.ndarray


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles in radians mapped to ``(-pi, pi]``."""
    a = np.asarray(a, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def to_complex(xz: np.ndarray) -> np.ndarray:
    """Floor points ``(..., 2)`` as ``[x, z]`` metres -> complex ``z + i x`` ``(...)``."""
    xz = np.asarray(xz, dtype=float)
    return xz[..., 1] + 1j * xz[..., 0]


def from_complex(c: np.ndarray) -> np.ndarray:
    """Complex ``z + i x`` ``(...)`` -> floor points ``(..., 2)`` as ``[x, z]``."""
    c = np.asarray(c)
    return np.stack([c.imag, c.real], axis=-1)


def from_ground(g: np.ndarray) -> Transform2D:
    """The transform of ground frames ``(..., 3)`` ``[x, z, heading]`` (local -> world).

    ``r = exp(i heading)``, ``p = z + i x``; for more than one frame by a compiled loop
    (:func:`choreo.kernels.ground_transforms`, the same bits: numpy's complex ``exp`` is several
    times slower than ``cos`` and ``sin``), for one frame numpy scalars."""
    g = np.asarray(g, dtype=float)
    if g.ndim < 2 or g.shape[-1] != 3:
        return Transform2D(np.exp(1j * g[..., 2]), g[..., 1] + 1j * g[..., 0])
    from . import kernels  # (numba, imported on first use: command-line start-up does without)

    flat = np.ascontiguousarray(g.reshape(-1, 3))
    r, p = np.empty(len(flat), complex), np.empty(len(flat), complex)
    kernels.ground_transforms(flat, r, p)
    return Transform2D(r.reshape(g.shape[:-1]), p.reshape(g.shape[:-1]))


def to_ground(t: Transform2D) -> np.ndarray:
    """Ground frames ``(..., 3)`` ``[x, z, heading]`` of transforms (heading in ``(-pi, pi]``)."""
    r, p = np.asarray(t.r), np.asarray(t.p)
    return np.stack([p.imag, p.real, np.angle(r)], axis=-1)


def identity(shape: tuple[int, ...] = ()) -> Transform2D:
    return Transform2D(np.ones(shape, complex), np.zeros(shape, complex))


def compose(a: Transform2D, b: Transform2D) -> Transform2D:
    """``a o b``: first ``b``, then ``a``; ``(r1 r2, p1 + r1 p2)``."""
    return Transform2D(a.r * b.r, a.p + a.r * b.p)


def inverse(a: Transform2D) -> Transform2D:
    """``a^-1`` with ``a o a^-1 = identity``: ``(conj r, -conj(r) p)``."""
    rc = np.conj(a.r)
    return Transform2D(rc, -rc * a.p)


def relative(a: Transform2D, b: Transform2D) -> Transform2D:
    """``a^-1 o b``: ``b`` seen from ``a``'s local frame."""
    rc = np.conj(a.r)
    return Transform2D(rc * b.r, rc * (b.p - a.p))


def apply_points(t: Transform2D, xz: np.ndarray) -> np.ndarray:
    """Floor points ``(..., 2)`` ``[x, z]`` mapped by ``t`` (broadcast), ``(..., 2)``."""
    return from_complex(t.r * to_complex(xz) + t.p)


def apply_ground(t: Transform2D, g: np.ndarray) -> np.ndarray:
    """Ground frames ``(..., 3)`` mapped by ``t``: ``to_ground(t o from_ground(g))``."""
    return to_ground(compose(t, from_ground(g)))


def ground_frames(rotations_world: np.ndarray, positions_world: np.ndarray, hips: int = 0) -> np.ndarray:
    """``(F, 3)`` ``[x, z, heading]`` per frame from world joint rotations ``(F, J, 4)`` and
    positions ``(F, J, 3)`` (metres, Y up) of a skeleton whose joint ``hips`` has its
    left-right axis along local +X and its forward along local +Z (the canonical Hips).

    ``x, z`` are the hips' world ``x, z``; the heading is that of the facing direction (see the
    module docstring): ``left x up`` with ``left`` the hips' world +X axis, blended with the
    hips' horizontal forward axis only when ``left`` tilts more than 60 degrees from horizontal.
    """
    q = np.asarray(rotations_world, dtype=float)[:, hips]
    left = qrot(q, _X)
    fwd = qrot(q, _Z)
    f_lr = np.stack([-left[:, 2], np.zeros(len(left)), left[:, 0]], axis=-1)  # left x up
    n_lr = np.linalg.norm(f_lr, axis=-1, keepdims=True)
    f_fw = fwd * np.array([1.0, 0.0, 1.0])
    lam = np.clip(1.0 - n_lr / 0.5, 0.0, 1.0)  # 0 while |left_horizontal| >= 0.5
    f = f_lr + lam * f_fw
    pos = np.asarray(positions_world, dtype=float)[:, hips]
    return np.stack([pos[:, 0], pos[:, 2], np.arctan2(f[:, 0], f[:, 2])], axis=-1)


def ground_frames_of(motion) -> np.ndarray:
    """:func:`ground_frames` of a :class:`~choreo.skeleton.Motion` on the canonical skeleton."""
    grot, gpos = motion.global_transforms()
    return ground_frames(grot, gpos)
