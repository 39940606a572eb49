"""Laplacian multi-character motion editing and time warping (paper §4 "Motion Editing", Eq. 6-8).

After assembly each character of a candidate scene has a ground trajectory (``(F, 3)``
``[x, z, heading]`` in the scene world, :mod:`choreo.ground`) and nominal frame times.  Cycle
sampling leaves small mismatches at the interactions; :func:`edit` removes them for all
characters at once, as Kim, Hyun, Kim and Lee (2009, "Synchronized multi-character motion
editing") do: a smooth deformation of every root trajectory that keeps its shape (its
Laplacian) and a smooth, monotone time warp, both sparse least squares.

Notation.  Characters ``c`` (tracks), frames ``k`` of a track, ``theta_k`` its heading
(radians, unwrapped along the track), ``p_k = z_k + i x_k`` its floor position (metres, complex
as in :mod:`choreo.ground`), ``t_k`` its time (s).  A tilde (``~``) is the value before editing.
``D2`` is the second difference ``a_{k-1} - 2 a_k + a_{k+1}`` at interior frames (the discrete
Laplacian of a curve; per frame, not per s^2).  Every weight is from :class:`EditConfig`.

Spatial energy (minimized over ``theta``, ``p`` of every character at once)::

    E_s = laplacian * sum_k ( |D2 p_k - exp(i (theta_k - ~theta_k)) D2 ~p_k|^2        (shape, m^2)
                              + angle_weight * (D2 theta_k - D2 ~theta_k)^2 )           (rad^2)
        + anchor * sum_k ( |p_k - ~p_k|^2 + angle_weight * (theta_k - ~theta_k)^2 )     (weak anchor)
        + sum_links c_k ( |D1 p_k - exp(i (theta_k - ~theta_k)) D1 ~p_k|^2                (steps: sliding)
                          + angle_weight * (D1 theta_k - D1 ~theta_k)^2 )
        + sum_interactions w * ( eq6_angle    * wrap(theta_j^l - theta_i^k - T_theta)^2   (Eq. 6)
                               + eq6_position * |p_j^l - p_i^k - exp(i theta_i^k) T_p|^2   (Eq. 6)
                               + eq8_distance * (|b_i^k,m - b_j^l,n| - d~)^2 )             (Eq. 8)

The position Laplacian is compared with the *original* Laplacian vector rotated by the
heading change at that frame, so a trajectory that turns keeps its shape in its own frame.
The anchor makes the solution unique (second differences alone ignore any affine change).

The step rows keep each frame-to-frame step of the root (``D1 p_k = p_{k+1} - p_k`` at every
link ``k`` of a track, and the heading's) as it was in the character's own frame: a changed
step is exactly what feet planted on the floor slide by, and the Laplacian alone does not see
it (a steady change of speed has no second difference).  Their weight is
``c_k = velocity * (velocity_speed / (s_k + velocity_speed))^2`` with ``s_k`` the assembled
root's speed over the link (m/s): full where the character stands, 2/3 at a 1.2 m/s walk, a
quarter at 5 m/s.  Every step is kept, a standing character's most, so a mismatch is spread
thinly over the stretch between constraints and goes into turning and rigid moves of whole
stretches (which change no step) rather than into a few frames of gliding.  Measured on 30
candidates of each example (planted feet: toes and ankles within 5 cm of their lowest and
slower than 0.2 m/s as assembled), the share of planted-foot frames sliding faster than 0.3 m/s
after editing fell from 7.5 / 2.5 / 22.9 / 40.8 % to 0.3 / 0.0 / 1.5 / 8.3 % (three_people /
tournament / payback / movie) with residuals unchanged and the Laplacian energy lower too
(0.1-0.7x); ``velocity_speed = 0.3`` (standing characters only: 1/25 at a walk) gave 0.5 / 0.4 /
6.1 / 9.3 % and up to twice the Laplacian energy, ``velocity`` 0.5-2 the same shares.  So a
correction is no longer local: a point load on a walker moves the whole stretch between
constraints a little (where the Laplacian alone bent ``1.41 (laplacian / anchor)^(1/4) = 45``
frames).

Interaction constraints are *soft*: heavily weighted rows, not hard KKT constraints, so
contradictory constraints still give an answer (with residuals reported).  Both characters of
an interaction move.

Eq. 8 moves body parts rigidly with their root: part ``m`` of ``i`` at frame ``k`` is
``b = exp(i (theta - ~theta)) (~b - ~p) + p`` on the floor, its height unchanged, with ``~b``
from the track's joint positions (:data:`choreo.annotations.BODY_PARTS`, canonical joints).

Solution, all in displacement form (unknown = change from the assembled trajectory, so no
constraint means exactly no change), every linear system as normal equations whose rows of
single tracks are banded (a frame meets its neighbours within two frames) and whose few
interaction rows couple tracks at a few frames; each is factorized by banded Cholesky with
the interaction frames' unknowns eliminated last (:class:`_Banded`; as stable as a general
sparse LU and, with no sparse matrices built per iteration, the editor 2-3 times faster):

1. headings alone: the heading rows are linear -> one least-squares solve;
2. positions with the headings of step 1: the rotated Laplacian targets and the Eq. 6
   translation rows become linear -> one solve (real matrix, complex right-hand side);
3. up to ``gauss_newton_iterations`` Newton steps on the whole energy, headings and positions
   together, Eq. 8 included (Gauss-Newton matrix plus the exact diagonal second-order terms of
   the rows nonlinear in the headings; Eq. 8's distance linearized around the current
   solution).  After each step the positions are re-solved for the new headings (exactly
   without Eq. 8 rows, by one Gauss-Newton step in the positions with them), then a
   backtracking line search.  Steps reuse the last factorization while it keeps its promise
   (chord steps); iteration stops when a step gains, or its model (a chord step's: the last
   factorization's) promises, less than ``gauss_newton_tolerance`` of the energy.  Steps 1-2
   alone (``gauss_newton_iterations = 0``) ignore how a heading change of ``i`` swings ``j``'s
   required place (by ``|T_p|`` per radian) and how Eq. 8 parts move; on scenes with partners
   about 1 m apart their energy is 15-20 % above the optimum.

Temporal energy (per character, coupled by Eq. 7)::

    E_t = time_laplacian * sum_k (D2 t_k - D2 ~t_k)^2 + time_anchor * sum_k (t_k - ~t_k)^2
        + sum_links r_k (D1 t_k - D1 ~t_k)^2                                           (clock rate)
        + sum_interactions w * eq7_time * (t_i^k - t_j^l)^2                             (Eq. 7)
    subject to  t_{k+1} - t_k >= min_step  (monotone)

The rate rows keep the clock running at its own speed where the body moves fast: slow motion of
a swing or a punch is what a viewer notices, of a still pose or an idle shuffle nobody does.
``r_k = time_activity * (a_k / (a_k + activity_speed))^2`` with ``a_k`` the fastest of hands, feet
and head relative to the hips over the link, as assembled (m/s; no rows on tracks without
positions).  Measured on 30 candidates each, the links warped by more than 20 % among those
with an end effector faster than 1.5 m/s fell from 49.6 to 5.0 % (movie) and 16.9 to 1.9 %
(three_people), all links warped that much from 45 to 10 % and 11 to 5 %; the largest Eq. 7
residual after editing rose from 6e-6 to 6e-4 s (``time_activity`` 10 gives 5e-3 s).

solved exactly (times come out monotone up to rounding, 1e-12 s): the unconstrained
solve; when it breaks monotonicity, a primal-dual active-set method (increments in the active
set are held at ``min_step`` by elimination: the frames they join move together) and, should
that not settle within ``time_pdas_iterations``, a primal active-set method from the feasible
nominal times, whose iterates are all monotone.  (``scipy.optimize.lsq_linear`` on the
increments would need the dense cumulative-sum matrix of the anchor rows.)

Metrics (:class:`EditResult`): spatial energy per frame (the Laplacian part of ``E_s`` without
the ``laplacian`` factor, m^2 + ``angle_weight`` * rad^2, summed over a track's interior frames
and divided by its frame count, mean over characters), temporal energy per frame (s^2, same
normalization), residuals of Eq. 6 (m, rad), Eq. 7 (s) and Eq. 8 (m) before and after editing,
the frames where two characters' bodies interpenetrate (:func:`find_interpenetrations`), and
how much planted feet slide after editing (:func:`foot_slide`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Sequence

import numpy as np
from scipy.linalg.lapack import dpotrf

from . import kernels
from .annotations import BODY_PARTS
from .ground import compose, from_ground, inverse, wrap_angle
from .retarget import CANONICAL

__all__ = [
    "Track", "Interaction", "EditConfig", "EditResult", "Residuals", "Penetration", "CAPSULES",
    "edit", "residuals", "apply_ground_edit", "resample_warped", "find_interpenetrations", "foot_slide",
]

#: Capsules around canonical bones: (from joint, to joint, radius in metres).  Radii of an adult
#: about 1.75 m tall (:data:`choreo.retarget.CANONICAL`), a little inside the skin so that a
#: touch is not a penetration: trunk 0.13-0.14, head 0.10, upper arm 0.05, forearm/hand 0.04,
#: thigh 0.07, shin 0.05, foot 0.04/0.03.
CAPSULES: tuple[tuple[str, str, float], ...] = (
    ("Hips", "Chest", 0.14),
    ("Chest", "Neck", 0.13),
    ("Neck", "Head", 0.05),
    ("Head", "Head_End", 0.10),
    *(
        (f"{s}{a}", f"{s}{b}", r)
        for s in ("Left", "Right")
        for a, b, r in (
            ("Shoulder", "Arm", 0.05), ("Arm", "ForeArm", 0.05), ("ForeArm", "Hand", 0.04),
            ("Hand", "Hand_End", 0.04), ("UpLeg", "Leg", 0.07), ("Leg", "Foot", 0.05),
            ("Foot", "Toe", 0.04), ("Toe", "Toe_End", 0.03),
        )
    ),
)


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class Track:
    """One character of one candidate scene, after assembly.

    ``ground``     ``(F, 3)``     ``[x, z, heading]`` (m, m, rad) in the scene world, per frame
    ``times``      ``(F,)``       s, nominal time of each frame on the scene clock (strictly increasing)
    ``positions``  ``(F, J, 3)``  optional world joint positions (m, Y up) on the canonical skeleton
                                  (:data:`choreo.retarget.CANONICAL` joint order), for Eq. 8 and
                                  interpenetration
    """

    name: str
    ground: np.ndarray
    times: np.ndarray
    positions: np.ndarray | None = None

    def __post_init__(self) -> None:
        g = np.asarray(self.ground, dtype=float)
        t = np.asarray(self.times, dtype=float)
        where = f"track {self.name!r}"
        if g.ndim != 2 or g.shape[1] != 3 or len(g) == 0:
            raise ValueError(f"{where}: ground must have shape (F, 3) [x, z, heading] with F >= 1, got {g.shape}")
        if t.shape != (len(g),):
            raise ValueError(f"{where}: times must have shape ({len(g)},) (one per ground frame), got {t.shape}")
        if not (np.isfinite(g).all() and np.isfinite(t).all()):
            raise ValueError(f"{where}: ground and times must be finite (found NaN or inf)")
        object.__setattr__(self, "ground", g)
        object.__setattr__(self, "times", t)
        if self.positions is not None:
            p = np.asarray(self.positions, dtype=float)
            if p.shape != (len(g), len(CANONICAL), 3):
                raise ValueError(
                    f"{where}: positions must have shape ({len(g)}, {len(CANONICAL)}, 3) (frames, canonical "
                    f"joints, xyz), got {p.shape}"
                )
            object.__setattr__(self, "positions", p)

    @property
    def n_frames(self) -> int:
        return len(self.ground)


@dataclass(frozen=True)
class Interaction:
    """One interpersonal constraint at an interaction / contact frame (Eq. 6-8).

    Character ``i`` at its frame ``k`` and character ``j`` at its frame ``l`` (track indices and
    frame indices into those tracks).  ``relative`` is the reference ``T``: ``j``'s ground frame
    in ``i``'s (``(x, z, theta)``: m to ``i``'s left, m forward, rad; :func:`choreo.ground.relative`),
    measured in the data.  ``parts`` (``i``'s part, ``j``'s part; keys of
    :data:`choreo.annotations.BODY_PARTS`) with ``distance`` (m, reference end-effector distance)
    add Eq. 8; both or neither.  ``weight`` scales all of this interaction's rows.
    """

    i: int
    k: int
    j: int
    l: int  # noqa: E741 -- the paper's name for j's frame
    relative: tuple[float, float, float]
    parts: tuple[str, str] | None = None
    distance: float | None = None
    weight: float = 1.0


@dataclass(frozen=True)
class EditConfig:
    """Weights and settings of :func:`edit` (see the module docstring for the energies).

    Spatial weights are per m^2 (positions) or, through ``angle_weight``, per rad^2 (headings);
    temporal weights per s^2.  Interaction rows are soft but heavy: with the defaults a
    constraint keeps well under 1 % of its mismatch.
    """

    laplacian: float = 1.0  # shape (Laplacian) preservation, per m^2 of second-difference change
    angle_weight: float = 1.12**2  # m^2 per rad^2 for heading terms: Eq. 3's w_a = 1.12 (m per rad), squared
    anchor: float = 1e-6  # weak anchor per m^2 of displacement at every frame; falloff ~1.41 (1e6)^(1/4) = 45 frames
    velocity: float = 1.0  # own-frame step preservation per m^2 (per frame), full where the root stands (sliding)
    velocity_speed: float = 5.0  # m/s; a frame whose root moves this fast has a quarter of that weight
    eq6_position: float = 100.0  # Eq. 6 translation rows, per m^2
    eq6_angle: float = 100.0  # Eq. 6 rotation rows, per rad^2
    eq8_distance: float = 100.0  # Eq. 8 end-effector distance rows, per m^2
    time_laplacian: float = 1.0  # time-warp smoothness, per s^2 of second-difference change
    time_anchor: float = 1e-6  # weak anchor of each frame's time, per s^2
    time_activity: float = 1.0  # clock-rate preservation per s^2 (per frame) where the body moves fast
    activity_speed: float = 1.0  # m/s; hands, feet or head this fast relative to the hips get a quarter of it
    eq7_time: float = 100.0  # Eq. 7 synchronization rows, per s^2
    min_step: float = 0.5 / 30.0  # s; the warped clock advances at least this much a frame (half speed at 30 fps)
    #: Joint refinement steps after the two linear solves (0: skip, no Eq. 8).  Measured on 40
    #: candidates of three_people: 4 steps and 2 give the same Eq. 6 / Eq. 8 residuals and energies
    #: within 5 % (mean Eq. 8 residual 0.052 m both), 2 costs 23 % less editing time, 1 leaves
    #: Eq. 8 residuals 5 % larger.
    gauss_newton_iterations: int = 2
    gauss_newton_tolerance: float = 1e-3  # stop when a step gains (or promises) less than this fraction of the energy
    time_pdas_iterations: int = 30  # primal-dual active-set cap before the primal active-set fallback
    time_primal_iterations: int = 5000  # cap of the primal active-set method (its iterates are always monotone)
    capsules: tuple[tuple[str, str, float], ...] = CAPSULES  # interpenetration bodies (canonical joints, m)
    penetration_tolerance: float = 0.01  # m; capsule overlap beyond this is an interpenetration (touching is not)
    fps: float = 30.0  # scene clock on which interpenetration is checked (Hz)

    def __post_init__(self) -> None:
        for name in ("laplacian", "angle_weight", "anchor", "time_laplacian", "time_anchor", "min_step",
                     "velocity_speed", "activity_speed"):
            if not getattr(self, name) > 0:
                raise ValueError(f"EditConfig.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("eq6_position", "eq6_angle", "eq8_distance", "eq7_time", "penetration_tolerance", "velocity",
                     "time_activity"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"EditConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.gauss_newton_iterations < 0 or self.time_pdas_iterations < 0:
            raise ValueError("EditConfig: iteration counts must be >= 0")
        if not self.fps > 0:
            raise ValueError(f"EditConfig.fps must be > 0, got {self.fps!r}")


# --------------------------------------------------------------------------- outputs


def _stats(a: np.ndarray) -> dict[str, float]:
    a = a[np.isfinite(a)]
    if len(a) == 0:
        return {"count": 0, "max": 0.0, "mean": 0.0}
    return {"count": int(len(a)), "max": float(a.max()), "mean": float(a.mean())}


@dataclass(frozen=True)
class Residuals:
    """Constraint residuals per interaction (``(n,)`` each, in the interactions' order).

    ``position``  Eq. 6 translation: ``|p_j - p_i - exp(i theta_i) T_p|`` (m), i.e. the distance
                  between ``j``'s actual and reference place in ``i``'s frame
    ``angle``     Eq. 6 rotation: ``|wrap(theta_j - theta_i - T_theta)|`` (rad)
    ``time``      Eq. 7: ``|t_i^k - t_j^l|`` (s)
    ``distance``  Eq. 8: ``| |b_i - b_j| - d~ |`` (m); NaN where the interaction has no parts or a
                  track has no positions
    """

    position: np.ndarray
    angle: np.ndarray
    time: np.ndarray
    distance: np.ndarray

    def summary(self) -> dict[str, dict[str, float]]:
        """``{"eq6_position": {"count", "max", "mean"}, "eq6_angle": ..., "eq7_time": ..., "eq8_distance": ...}``."""
        return {
            "eq6_position": _stats(self.position),
            "eq6_angle": _stats(self.angle),
            "eq7_time": _stats(self.time),
            "eq8_distance": _stats(self.distance),
        }


class Penetration(NamedTuple):
    """Two characters' bodies overlapping at one frame of the scene clock."""

    time: float  # s, scene clock (a multiple of 1 / EditConfig.fps)
    i: int  # track indices, i < j
    j: int
    depth: float  # m, deepest capsule overlap (sum of radii minus distance)


@dataclass(frozen=True)
class EditResult:
    """What :func:`edit` returns; per-track arrays are in the tracks' order.

    ``ground``          per track ``(F, 3)`` edited ``[x, z, heading]`` (m, m, rad in (-pi, pi]), scene world
    ``times``           per track ``(F,)`` warped frame times (s, scene clock; steps >= min_step - 1e-12)
    ``root_offsets``    per track ``(F, 3)`` ``[dx, dz, dheading]`` = edited minus assembled (m, m, rad)
    ``spatial_energy``  per frame, mean over characters (m^2 + angle_weight rad^2; module docstring)
    ``temporal_energy`` per frame, mean over characters (s^2)
    ``spatial_energy_per_track``, ``temporal_energy_per_track``  ``(N,)`` the same per character
    ``before``, ``after``  :class:`Residuals` of the assembled and the edited scene
    ``interpenetrations``  :class:`Penetration` per overlapping (frame, pair), after editing, time order
                        (``penetrations``: the same as one record array)
    ``foot_slide``, ``foot_slide_share``  planted feet after editing: mean horizontal speed (m/s)
                        and share sliding faster than :data:`SLIDING_SPEED` (:func:`foot_slide`;
                        0 for tracks without positions)
    ``info``            solver facts: ``gauss_newton_costs`` (``E_s`` after steps 1-2 and after each
                        Newton iteration), ``unknowns_spatial``, ``time_method`` (``none``,
                        ``unconstrained``, ``pdas`` or ``primal``), ``time_active`` (increments
                        held at ``min_step``), ``time_iterations`` (and ``time_converged`` for primal)
    """

    ground: tuple[np.ndarray, ...]
    times: tuple[np.ndarray, ...]
    root_offsets: tuple[np.ndarray, ...]
    spatial_energy: float
    temporal_energy: float
    spatial_energy_per_track: np.ndarray
    temporal_energy_per_track: np.ndarray
    before: Residuals
    after: Residuals
    penetrations: np.ndarray  # (P,) records time, i, j, depth: the interpenetrations as one array
    info: dict[str, Any] = field(default_factory=dict)
    foot_slide: float = 0.0
    foot_slide_share: float = 0.0

    @property
    def interpenetrations(self) -> tuple[Penetration, ...]:
        return tuple(Penetration(*r) for r in self.penetrations.tolist())

    def metrics(self) -> dict[str, Any]:
        """The JSON-ready per-candidate metrics (energies, residual summaries, interpenetrations)."""
        return {
            "spatial_energy": self.spatial_energy,
            "temporal_energy": self.temporal_energy,
            "residuals_before": self.before.summary(),
            "residuals_after": self.after.summary(),
            "interpenetration_frames": len(self.penetrations),
            "interpenetration_max_depth": float(self.penetrations["depth"].max()) if len(self.penetrations) else 0.0,
            "foot_slide": self.foot_slide,
            "foot_slide_share": self.foot_slide_share,
        }


# --------------------------------------------------------------------------- layout and linear algebra


class _Layout:
    """All tracks' frames on one concatenated axis (``n`` frames)."""

    def __init__(self, sizes: np.ndarray) -> None:
        self.sizes = sizes
        self.starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        self.n = int(sizes.sum())
        self.owner = np.repeat(np.arange(len(sizes)), sizes)
        self.local = np.arange(self.n) - self.starts[self.owner]
        self.interior = np.flatnonzero((self.local >= 1) & (self.local <= sizes[self.owner] - 2))
        #: ``(n - 1,)`` bool: frames ``k`` and ``k + 1`` belong to one track (``k`` is a link)
        self.within = self.owner[:-1] == self.owner[1:]
        #: link g joins frames g and g + 1 of the same track
        self.links = np.flatnonzero(self.within)
        #: frames of each interior frame's second difference, ``(m, 3)``
        self.stencil = self.interior[:, None] + np.arange(-1, 2)

    def d2(self, x: np.ndarray) -> np.ndarray:
        """Second differences ``(m,)`` of ``x (n,)`` at the interior frames (real or complex): the
        sums of a sparse ``(m, n)`` matrix product, in its order."""
        g = self.interior
        return (x[g - 1] + -2.0 * x[g]) + x[g + 1]

    def d2t(self, y: np.ndarray) -> np.ndarray:
        """``D2^T y`` ``(n,)`` for ``y (m,)`` at the interior frames (interior frames are distinct,
        so each scatter adds once per frame; the terms in the order a sparse product sums them)."""
        g = self.interior
        out = np.zeros(self.n, dtype=np.result_type(y, float))
        out[g + 1] += y
        out[g] += -2.0 * y
        out[g - 1] += y
        return out

    def segments(self, dof: int = 1, interleaved: bool = True) -> list[tuple[int, int]]:
        """Each track's range of unknowns when every frame has ``dof`` of them: ``dof``
        consecutive unknowns a frame (``interleaved``) or ``dof`` stacked copies of the frame axis."""
        ends = self.starts + self.sizes
        if interleaved:
            return [(dof * a, dof * b) for a, b in zip(self.starts, ends)]
        return [(k * self.n + a, k * self.n + b) for k in range(dof) for a, b in zip(self.starts, ends)]

    def split(self, a: np.ndarray) -> tuple[np.ndarray, ...]:
        return tuple(np.split(a, self.starts[1:]))

    def per_track_sum(self, values_at_interior: np.ndarray) -> np.ndarray:
        return np.bincount(self.owner[self.interior], weights=values_at_interior, minlength=len(self.sizes))


_D2 = np.array([1.0, -2.0, 1.0])  # second-difference stencil
_NO_STEPS = np.zeros(0)  # step weights of a problem without step rows


def _d1t(y: np.ndarray) -> np.ndarray:
    """``D1^T y`` ``(n,)`` for ``y`` ``(n - 1,)`` per ``k`` (``D1 a = a_{k+1} - a_k``, real or complex).

    Step rows are kept at every ``k < n - 1``, with weight 0 where ``k`` and ``k + 1`` are two
    tracks: the arithmetic stays on contiguous slices."""
    out = np.zeros(len(y) + 1, dtype=y.dtype)
    out[:-1] -= y
    out[1:] += y
    return out


class _BandGram:
    """The lower band of ``G = R^T R`` for rows ``R`` with entries in fixed columns.

    ``cols (rows, q)``: the columns of each row's ``q`` entries (they may repeat: entries of a
    row in one column add); every row must span at most ``u`` columns.  :meth:`__call__` takes
    the values ``(rows, q)`` and returns ``G``'s band ``(u + 1, n)`` in LAPACK lower storage
    (``ab[d, c] = G[c + d, c]``), summed row by row in a compiled loop (:func:`choreo.kernels.band_gram`).
    """

    def __init__(self, cols: np.ndarray, n: int, u: int) -> None:
        self.cols, self.n, self.u = np.ascontiguousarray(cols, dtype=np.int64), int(n), int(u)

    def __call__(self, vals: np.ndarray) -> np.ndarray:
        out, widest = kernels.band_gram(self.cols, np.ascontiguousarray(vals, dtype=float), self.n, self.u)
        if widest > self.u:
            raise ValueError(f"_BandGram: a row spans {widest} columns, more than the band {self.u}")
        return out


class _Rows(NamedTuple):
    """A few sparse rows ``(count, n)``: ``vals[e]`` at ``(rows[e], cols[e])`` (repeats add)."""

    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    count: int

    @staticmethod
    def pairs(gi: np.ndarray, gj: np.ndarray, scale: np.ndarray) -> _Rows:
        """Rows ``scale * (x[gj] - x[gi])``."""
        r = np.arange(len(gi))
        return _Rows(np.concatenate([r, r]), np.concatenate([gj, gi]), np.concatenate([scale, -scale]), len(gi))

    def dot(self, x: np.ndarray) -> np.ndarray:
        """``R x`` for a vector ``x``."""
        return _scatter(self.rows, self.vals * x[self.cols], self.count)

    def tdot(self, y: np.ndarray, n: int) -> np.ndarray:
        """``R^T y`` ``(n,)`` for ``y`` ``(count,)``."""
        return _scatter(self.cols, self.vals * y[self.rows], n)

    def remap(self, to: np.ndarray) -> _Rows:
        """The rows on new columns ``to[col]``; entries whose ``to`` is negative are dropped."""
        c = to[self.cols]
        keep = c >= 0
        return _Rows(self.rows[keep], c[keep], self.vals[keep], self.count)


def _scatter(index: np.ndarray, w: np.ndarray, n: int) -> np.ndarray:
    """``out[index[e]] += w[e]`` into zeros ``(n,)`` (real or complex ``w``)."""
    if np.iscomplexobj(w):
        return np.bincount(index, w.real, n) + 1j * np.bincount(index, w.imag, n)
    return np.bincount(index, w, n).astype(float, copy=False)  # (bincount of nothing is int)


class _BandFactor:
    """The banded part of a :class:`_Banded` system, which coupling rows on ``iface`` reuse.

    ``A`` (lower band ``(bw + 1, N)``, block-diagonal over ``segments``) with the unknowns
    ``iface`` (sorted) eliminated last: ``l``, ``inv`` the banded Cholesky factor of ``A_RR``
    (``A`` with the interface rows and columns cleared and a unit diagonal there:
    :func:`choreo.kernels.band_factor`), ``W = L_R^-1 A_RI`` and ``base = A_II - W^T W``.
    ``W`` is block-diagonal by segment (a segment's interface columns are nonzero from the first
    of them to the segment's end), so it is kept as ``blocks`` ``(S', 5)`` ``[st, b, c0, c1,
    offset]`` -- rows ``st:b``, columns ``c0:c1``, stored row by row at ``flat[offset:]`` (a
    scene of 20 characters with 60,000 frames and 70 interactions: 30 MB instead of a dense
    640 MB).  The factorization, ``W``'s forward substitutions (a segment's interface columns
    together, to its end) and the solves are compiled loops (:mod:`choreo.kernels`).  Raises
    ``numpy.linalg.LinAlgError`` when ``A_RR`` is not positive definite.
    """

    def __init__(self, ab: np.ndarray, iface: np.ndarray, segments: Sequence[tuple[int, int]]) -> None:
        iface = self.iface = np.asarray(iface, np.int64)
        k = len(iface)
        ab = np.ascontiguousarray(ab, dtype=float)
        self.l, self.inv, info = kernels.band_factor(ab, iface)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded matrix not positive definite (pivot of unknown {info - 1})")
        self.blocks, self.flat = np.zeros((0, 5), np.int64), np.zeros(0)
        self.base = np.zeros((k, k))
        if not k:
            return
        bounds = np.asarray(segments, np.int64).reshape(-1, 2)
        owner = np.searchsorted(bounds[:, 1], iface, side="right")  # segment of each interface unknown
        self.base, self.blocks, self.flat = kernels.interface_solve(ab, self.l, self.inv, iface, owner, bounds)

    def scaled(self, a: float) -> _BandFactor:
        """The factor of ``a A`` (``a > 0``): ``sqrt(a) L``, ``sqrt(a) W`` and ``a`` times the base."""
        out = object.__new__(_BandFactor)
        r = float(np.sqrt(a))
        out.iface, out.l, out.inv, out.base = self.iface, r * self.l, self.inv / r, a * self.base
        out.blocks, out.flat = self.blocks, r * self.flat
        return out

    def twice(self, n: int) -> _BandFactor:
        """The factor of ``A`` twice, block-diagonally (``2 n`` unknowns, this one's ``n``), with the
        interface in both copies: its pieces are this one's, repeated (the factorization of a
        block-diagonal band is the blocks' own, bit for bit)."""
        out = object.__new__(_BandFactor)
        k = len(self.iface)
        out.iface = np.concatenate([self.iface, n + self.iface])
        out.l, out.inv = np.concatenate([self.l, self.l]), np.concatenate([self.inv, self.inv])
        out.blocks = np.concatenate([self.blocks, self.blocks + np.array([n, n, k, k, len(self.flat)])])
        out.flat = np.concatenate([self.flat, self.flat])
        out.base = np.zeros((2 * k, 2 * k))
        out.base[:k, :k] = out.base[k:, k:] = self.base
        return out


class _Banded:
    """Solves ``(A + U^T U) x = b`` for a banded SPD ``A`` and a few sparse coupling rows ``U``.

    ``A`` is given by its lower band ``(u + 1, N)`` (:class:`_BandGram` storage) and is
    block-diagonal over ``segments`` (the tracks: a frame is coupled to its neighbours only);
    ``U`` (:class:`_Rows`, ``(r, N)``) holds the interaction rows that couple tracks.  The matrix
    is factorized by block Cholesky with the unknowns the interaction rows touch (the interface
    ``I``) eliminated last (:class:`_BandFactor`): the rest ``R`` keeps ``A``'s band, ``W =
    L_R^-1 A_RI`` takes one forward substitution per interface column, within its own segment
    (so ``W^T W`` is block-diagonal by segment), and the interface's Schur complement ``A_II +
    (U^T U)_II - W^T W`` is small and dense (LAPACK ``potrf``).  This is Cholesky of the whole
    matrix in another order, so as stable as that (a Woodbury update of ``A`` is not: ``A``
    alone is nearly singular -- the weak anchors -- and its solution cancels against the
    update).  ``factor``: a :class:`_BandFactor` of this ``A`` whose interface holds every
    column of ``U`` (then ``ab`` and ``segments`` are not used), so that systems differing
    only in their coupling rows share the banded work.  Raises ``numpy.linalg.LinAlgError``
    when the matrix is not positive definite.  (SuperLU on the whole sparse matrix took 2-3 times
    longer here: ~2,600 frames, 20-odd interaction rows; 6.8 ms for a Newton matrix.)
    """

    def __init__(self, ab: np.ndarray | None, u: _Rows | None, segments: Sequence[tuple[int, int]] = (),
                 factor: _BandFactor | None = None) -> None:
        cols = np.zeros(0, int) if u is None else u.cols
        if factor is None:
            factor = _BandFactor(ab, np.unique(cols), segments)
        f = self.f = factor
        self.schur = np.zeros((0, 0))
        if not len(f.iface):
            return
        at = np.searchsorted(f.iface, cols)
        if len(cols) and not np.array_equal(f.iface[np.minimum(at, len(f.iface) - 1)], cols):
            raise ValueError("_Banded: the factor's interface lacks columns of the coupling rows")
        uu = np.zeros((u.count if u is not None else 0, len(f.iface)))
        if u is not None:
            np.add.at(uu, (u.rows, at), u.vals)
        # LAPACK directly (as scipy's cho_factor calls it, without its per-call checks)
        schur, info = dpotrf(f.base + uu.T @ uu, lower=0, clean=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"interface matrix not positive definite (LAPACK potrf info {info})")
        self.schur = np.ascontiguousarray(schur)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``x`` ``(N,)`` or ``(N, k)`` for ``rhs`` of the same shape (:func:`choreo.kernels.band_solve`)."""
        f = self.f
        b = np.array(rhs, dtype=float, order="F")  # a copy, its columns solved in place
        for col in (b,) if b.ndim == 1 else b.T:
            kernels.band_solve(f.l, f.inv, f.iface, f.blocks, f.flat, self.schur, col)
        return b


# --------------------------------------------------------------------------- constraints


class _Constraints(NamedTuple):
    gi: np.ndarray  # (n_c,) global frame of i at k
    gj: np.ndarray  # (n_c,) global frame of j at l
    t_p: np.ndarray  # (n_c,) complex reference offset z + i x
    t_theta: np.ndarray  # (n_c,) rad
    weight: np.ndarray  # (n_c,)
    e8: np.ndarray  # (n_8,) indices of interactions with an Eq. 8 row
    q_i: np.ndarray  # (n_8,) complex: i's part on the floor relative to i's root, world axes (before editing)
    q_j: np.ndarray  # (n_8,) complex, same for j
    dy: np.ndarray  # (n_8,) m, height of i's part minus j's
    d_ref: np.ndarray  # (n_8,) m


@functools.lru_cache(maxsize=1)
def _part_joints() -> dict[str, np.ndarray]:
    """Each body part's joints as indices into the canonical skeleton (read-only; made once)."""
    out = {p: np.array([CANONICAL.index(j) for j in joints]) for p, joints in BODY_PARTS.items()}
    for a in out.values():
        a.setflags(write=False)
    return out


def _constraints(tracks: Sequence[Track], interactions: Sequence[Interaction], layout: _Layout) -> _Constraints:
    n_t = len(tracks)
    parts = _part_joints()
    rows = []
    e8, qi, qj, dy, dref = [], [], [], [], []
    for n, it in enumerate(interactions):
        where = f"interactions[{n}]"
        for name, c in (("i", it.i), ("j", it.j)):
            if not (isinstance(c, (int, np.integer)) and 0 <= c < n_t):
                raise ValueError(f"{where}.{name}: track index {c!r} out of range (there are {n_t} tracks)")
        if it.i == it.j:
            raise ValueError(f"{where}: i and j are both track {it.i}; an interaction needs two characters")
        for name, c, f in (("k", it.i, it.k), ("l", it.j, it.l)):
            if not (isinstance(f, (int, np.integer)) and 0 <= f < tracks[c].n_frames):
                raise ValueError(
                    f"{where}.{name}: frame {f!r} outside track {tracks[c].name!r} (0..{tracks[c].n_frames - 1})"
                )
        rel = np.asarray(it.relative, dtype=float)
        if rel.shape != (3,) or not np.isfinite(rel).all():
            raise ValueError(f"{where}.relative: must be three finite numbers (x, z, theta), got {it.relative!r}")
        if not (np.isfinite(it.weight) and it.weight >= 0):
            raise ValueError(f"{where}.weight: must be finite and >= 0, got {it.weight!r}")
        if (it.parts is None) != (it.distance is None):
            raise ValueError(f"{where}: parts and distance go together (Eq. 8 needs both), got one of them")
        rows.append((layout.starts[it.i] + it.k, layout.starts[it.j] + it.l, rel[1] + 1j * rel[0], rel[2], it.weight))
        if it.parts is None:
            continue
        if len(it.parts) != 2 or any(p not in BODY_PARTS for p in it.parts):
            raise ValueError(f"{where}.parts: need two body parts from {', '.join(BODY_PARTS)}; got {it.parts!r}")
        if not (np.isfinite(it.distance) and it.distance >= 0):
            raise ValueError(f"{where}.distance: must be a finite distance >= 0 (m), got {it.distance!r}")
        pi, pj = tracks[it.i].positions, tracks[it.j].positions
        if pi is None or pj is None:
            continue  # no body to measure: Eq. 8 is skipped for this interaction (residual NaN)
        bi = pi[it.k, parts[it.parts[0]]].mean(0)
        bj = pj[it.l, parts[it.parts[1]]].mean(0)
        gi, gj = tracks[it.i].ground[it.k], tracks[it.j].ground[it.l]
        e8.append(n)
        qi.append((bi[2] - gi[1]) + 1j * (bi[0] - gi[0]))
        qj.append((bj[2] - gj[1]) + 1j * (bj[0] - gj[0]))
        dy.append(bi[1] - bj[1])
        dref.append(float(it.distance))
    if rows:
        gi_, gj_, tp, tt, w = (np.array(c) for c in zip(*rows))
    else:
        gi_ = gj_ = np.zeros(0, int)
        tp, tt, w = np.zeros(0, complex), np.zeros(0), np.zeros(0)
    return _Constraints(
        gi_.astype(int), gj_.astype(int), tp.astype(complex), tt.astype(float), w.astype(float),
        np.array(e8, int), np.array(qi, complex), np.array(qj, complex), np.array(dy, float), np.array(dref, float),
    )


def _eq8_distance(con: _Constraints, theta: np.ndarray, dtheta: np.ndarray, p: np.ndarray):
    """Eq. 8 at the current solution: ``(u, norm)`` with ``u`` the horizontal part offset (complex)."""
    e = con.e8
    gi, gj = con.gi[e], con.gj[e]
    wi = np.exp(1j * dtheta[gi]) * con.q_i
    wj = np.exp(1j * dtheta[gj]) * con.q_j
    u = (wi + p[gi]) - (wj + p[gj])
    return u, np.sqrt(np.abs(u) ** 2 + con.dy**2), wi, wj


def residuals(tracks: Sequence[Track], interactions: Sequence[Interaction]) -> Residuals:
    """Residuals of Eq. 6-8 of ``tracks`` as they are (:class:`Residuals`)."""
    layout = _Layout(np.array([t.n_frames for t in tracks], int))
    con = _constraints(tracks, interactions, layout)
    g = np.concatenate([t.ground for t in tracks])
    t = np.concatenate([t.times for t in tracks])
    return _residuals(con, g[:, 2], g[:, 1] + 1j * g[:, 0], np.zeros(layout.n), t)


def _residuals(con: _Constraints, theta, p, dtheta, t) -> Residuals:
    gi, gj = con.gi, con.gj
    pos = np.abs(p[gj] - p[gi] - np.exp(1j * theta[gi]) * con.t_p)
    ang = np.abs(wrap_angle(theta[gj] - theta[gi] - con.t_theta))
    dist = np.full(len(gi), np.nan)
    if len(con.e8):
        _, norm, _, _ = _eq8_distance(con, theta, dtheta, p)
        dist[con.e8] = np.abs(norm - con.d_ref)
    return Residuals(pos, ang, np.abs(t[gi] - t[gj]), dist)


# --------------------------------------------------------------------------- spatial solve


_MAX_STEP_HEADING = 0.5  # rad, largest heading change of one Newton step (see gauss_newton)
_MAX_STEP_POSITION = 0.5  # m, largest position change of one Newton step


def _step_weights(layout: _Layout, p0: np.ndarray, times: np.ndarray | None, cfg: EditConfig) -> np.ndarray:
    """``(n - 1,)`` weight of each step row: ``velocity * (v0 / (speed + v0))^2`` with ``speed`` the
    assembled root's floor speed from frame ``k`` to ``k + 1`` (m/s; ``times`` the frames' nominal
    times, 30 fps when None) and ``v0 = velocity_speed``: full where the character stands, a
    quarter at ``v0``; 0 between two tracks."""
    dt = np.full(layout.n - 1, 1.0 / 30.0) if times is None else np.maximum(np.diff(times), 1e-6)
    speed = np.abs(np.diff(p0)) / dt
    return np.where(layout.within, cfg.velocity * (cfg.velocity_speed / (speed + cfg.velocity_speed)) ** 2, 0.0)


class _Linearized(NamedTuple):
    """The spatial energy's derivatives at one point (see :meth:`_Spatial.residual`)."""

    grad: np.ndarray  # (3 n,) J^T r over all rows, interleaved (theta, z, x) per frame
    gram: np.ndarray | None  # (7, 3 n) lower band of J_w^T J_w (the rows of single tracks), or None
    j_c: _Rows  # (r, 3 n) Jacobian of the interaction rows
    h: np.ndarray  # (n,) diagonal second-order term sum_m r_m d^2 r_m / d theta_g^2


class _Spatial:
    """The spatial problem on the concatenated axis; unknowns are per-frame displacements.

    In the joint problem the unknowns of frame ``g`` are ``3 g + (0, 1, 2)`` = ``(theta, z, x)``,
    so the rows of single tracks (Laplacians, anchors) give a banded normal matrix (band 6) and
    the interaction rows are a few sparse rows on top (:class:`_Banded`).
    """

    def __init__(self, layout: _Layout, ground: np.ndarray, con: _Constraints, cfg: EditConfig,
                 times: np.ndarray | None = None) -> None:
        self.layout, self.con, self.cfg = layout, con, cfg
        n, m = layout.n, len(layout.interior)
        self.theta0 = np.empty(n)  # each track's headings unwrapped (numpy's unwrap, compiled)
        kernels.unwrap_segments(np.ascontiguousarray(ground[:, 2], dtype=float),
                                np.append(layout.starts, n).astype(np.int64), self.theta0)
        self.p0 = ground[:, 1] + 1j * ground[:, 0]
        self.L0t = layout.d2(self.theta0)
        self.L0p = layout.d2(self.p0)
        self.sw = np.sqrt(con.weight)
        # interleaved (theta, z, x) unknowns -> stacked (z..., x...) of the positions-only problem
        self._to_p = np.stack([np.full(n, -1), np.arange(n), n + np.arange(n)], -1).ravel()
        # Q = laplacian D2^T D2 + D1^T C D1 + anchor I per track (pentadiagonal; C the step
        # weights): the matrix of headings (times angle_weight) and of positions for fixed headings
        st, g = layout.stencil, layout.interior
        sl = np.sqrt(cfg.laplacian)
        q = _BandGram(st, n, 2)(np.broadcast_to(sl * _D2, (m, 3)))
        # step rows sv_k (a_{k+1} - a_k - rotated original step) for k < n - 1, weighted by how
        # still the root stands there (see _step_weights)
        self.sv = np.sqrt(_step_weights(layout, self.p0, times, cfg)) if cfg.velocity > 0 else None
        k = np.arange(n - 1)
        self.V0p = np.diff(self.p0)
        if self.sv is not None:
            q += _BandGram(np.column_stack([k, k + 1]), n, 2)(self.sv[:, None] * np.array([-1.0, 1.0]))
        # the parts of the Gauss-Newton band (interleaved theta, z, x) that do not depend on the
        # point: Q for z and for x; the heading Laplacians and steps; the anchors; and the
        # heading-heading products of the rotated rows (|exp(i dtheta) L0p| = |L0p|).  The rest,
        # heading with position, is added per point (residual).  The heading Laplacians and steps
        # are Q's rows times sqrt(angle_weight), so their products are angle_weight Q.
        g0 = np.zeros((7, 3 * n))
        for d in range(3):
            g0[3 * d, 1::3] = g0[3 * d, 2::3] = q[d]
            g0[3 * d, 0::3] = cfg.angle_weight * q[d]
        q[0] += cfg.anchor
        self.q = q
        g0[0] += np.tile([cfg.anchor * cfg.angle_weight, cfg.anchor, cfg.anchor], n)
        g0[0, 3 * g] += cfg.laplacian * np.abs(self.L0p) ** 2
        if self.sv is not None:
            g0[0, 3 * k] += self.sv**2 * np.abs(self.V0p) ** 2
        self._gram0 = g0
        self._qf: _BandFactor | None = None
        self._p_solver: _Banded | None = None
        self._pp_factor: _BandFactor | None = None  # positions-only Gauss-Newton (see _project)
        self._rot: tuple[np.ndarray, np.ndarray] | None = None  # (theta, exp(i (theta - theta0))) of the last residual
        # the interaction rows' weights and their Jacobian's rows and columns (residual): Eq. 6
        # angle, translation real and imaginary, then Eq. 8 (six entries a row)
        gi, gj, e = con.gi, con.gj, con.e8
        nc, ic = len(gi), np.arange(len(gi))
        rows = [ic, ic, ic + nc, ic + nc, ic + nc, ic + 2 * nc, ic + 2 * nc, ic + 2 * nc]
        cols = [3 * gj, 3 * gi, 3 * gj + 1, 3 * gi + 1, 3 * gi, 3 * gj + 2, 3 * gi + 2, 3 * gi]
        if len(e):
            ge, he = gi[e], gj[e]
            rows += [np.arange(len(e)) + 3 * nc] * 6
            cols += [3 * ge + 1, 3 * ge + 2, 3 * ge, 3 * he + 1, 3 * he + 2, 3 * he]
        self.s6a, self.s6p, self.s8 = (np.sqrt(cfg.eq6_angle) * self.sw, np.sqrt(cfg.eq6_position) * self.sw,
                                       np.sqrt(cfg.eq8_distance) * self.sw[e])
        self._coupling_rows, self._coupling_cols = np.concatenate(rows), np.concatenate(cols)

    # -- the two linear stages
    def headings(self) -> np.ndarray:
        """Step 1: headings from the heading rows alone (linear)."""
        cfg, con = self.cfg, self.con
        if not len(con.gi):
            return self.theta0.copy()
        s = self.s6a
        c = _Rows.pairs(con.gi, con.gj, s)
        err = wrap_angle(self.theta0[con.gj] - self.theta0[con.gi] - con.t_theta)
        solver = _Banded(None, c, factor=self._q_factor().scaled(cfg.angle_weight))
        return self.theta0 + solver.solve(c.tdot(-s * err, self.layout.n))

    def _q_factor(self) -> _BandFactor:
        """``Q``'s band factor with the interaction frames as interface: steps 1 and 2 and the
        positions-only Gauss-Newton steps (:meth:`_project`) all solve with it (scaled, twice)."""
        if self._qf is None:
            g = np.unique(np.concatenate([self.con.gi, self.con.gj]))
            self._qf = _BandFactor(self.q, g, self.layout.segments())
        return self._qf

    def positions(self, theta: np.ndarray) -> np.ndarray:
        """Step 2: the best positions for headings ``theta`` without Eq. 8 rows (linear; the
        matrix does not depend on ``theta``, so it is factorized once and reused)."""
        cfg, con = self.cfg, self.con
        s = self.s6p
        c = _Rows.pairs(con.gi, con.gj, s)
        if self._p_solver is None:
            self._p_solver = _Banded(None, c, factor=self._q_factor())
        rot = np.exp(1j * (theta - self.theta0)) - 1.0
        lap = cfg.laplacian * self.layout.d2t(rot[self.layout.interior] * self.L0p)
        if self.sv is not None:
            lap += _d1t(self.sv**2 * rot[:-1] * self.V0p)
        target = np.exp(1j * theta[con.gi]) * con.t_p
        rhs = lap + c.tdot(s * (target - (self.p0[con.gj] - self.p0[con.gi])), self.layout.n)
        if not np.any(rhs):
            return self.p0.copy()
        x = self._p_solver.solve(np.stack([rhs.real, rhs.imag], -1))
        return self.p0 + x[:, 0] + 1j * x[:, 1]

    # -- the joint nonlinear problem
    def residual(self, theta: np.ndarray, p: np.ndarray, jacobian: bool, gram: bool = True):
        """The whole spatial energy: ``(within, r_coupling, linearized)``.

        ``within`` is the sum of squares of the rows of single tracks (Laplacians, anchors, steps:
        :func:`choreo.kernels.spatial_within`, a compiled loop over the frames), ``r_coupling``
        the interaction rows (Eq. 6 angle, Eq. 6 translation real and imaginary, Eq. 8).  With
        ``jacobian``, ``linearized`` is a :class:`_Linearized` (w.r.t. the interleaved frame
        unknowns ``(theta, z, x)``; its ``gram`` only with ``gram``), else None.
        """
        cfg, con, lay = self.cfg, self.con, self.layout
        n = lay.n
        if self._rot is None or not np.array_equal(self._rot[0], theta):  # line searches repeat a theta
            self._rot = (theta.copy(), kernels.rotations(theta, self.theta0))
        within, grad, band, h = kernels.spatial_within(
            theta, p, self.theta0, self.p0, self.L0t, self.L0p, lay.interior,
            self.sv if self.sv is not None else _NO_STEPS, self.V0p, float(cfg.laplacian),
            float(cfg.angle_weight), float(cfg.anchor), jacobian, jacobian and gram, self._gram0, self._rot[1])
        gi, gj, e = con.gi, con.gj, con.e8
        s6a, s6p, s8 = self.s6a, self.s6p, self.s8
        v = np.exp(1j * theta[gi]) * con.t_p
        e6p = p[gj] - p[gi] - v
        parts = [s6a * wrap_angle(theta[gj] - theta[gi] - con.t_theta), s6p * e6p.real, s6p * e6p.imag]
        if len(e):
            u, norm, wi, wj = _eq8_distance(con, theta, theta - self.theta0, p)
            parts.append(s8 * (norm - con.d_ref))
        r_c = np.concatenate(parts)
        if not jacobian:
            return within, r_c, None
        vals = [s6a, -s6a, s6p, -s6p, s6p * v.imag, s6p, -s6p, -s6p * v.real]
        if len(e):
            f = s8 / np.maximum(norm, 1e-9)
            vals += [f * u.real, f * u.imag, f * np.real(np.conj(u) * 1j * wi),
                     -f * u.real, -f * u.imag, -f * np.real(np.conj(u) * 1j * wj)]
        j_c = _Rows(self._coupling_rows, self._coupling_cols, np.concatenate(vals), len(r_c))
        grad += j_c.tdot(r_c, 3 * n)
        # Eq. 6 translation is nonlinear in theta too (diagonal): its second-order term
        np.add.at(h, gi, s6p**2 * np.real(np.conj(e6p) * v))
        return within, r_c, _Linearized(grad, band if gram else None, j_c, h)

    def cost(self, theta: np.ndarray, p: np.ndarray) -> float:
        within, r_c, _ = self.residual(theta, p, False)
        return float(within + r_c @ r_c)

    def _project(self, theta: np.ndarray, p: np.ndarray, cache: dict) -> np.ndarray:
        """The best positions for headings ``theta``.

        Every row is linear in ``p`` for fixed headings except Eq. 8's: without Eq. 8 rows this
        is step 2's exact solve (reusing its factorization); with them, one Gauss-Newton step in
        ``p`` alone from ``p``, whose matrix (``Q`` for ``z`` and for ``x``, stacked, plus the
        interaction rows) is factorized once per ``cache`` (one Newton iteration: its line
        search tries several ``theta``).
        """
        if not len(self.con.e8):
            return self.positions(theta)
        n = self.layout.n
        _, _, lin = self.residual(theta, p, True, gram=False)
        grad = np.concatenate([lin.grad[1::3], lin.grad[2::3]])  # (z..., x...)
        if not np.any(grad):
            return p
        if "solver" not in cache:
            if self._pp_factor is None:  # Q for z and for x, the interaction frames' z and x as interface
                self._pp_factor = self._q_factor().twice(n)
            cache["solver"] = _Banded(None, lin.j_c.remap(self._to_p), factor=self._pp_factor)
        d = cache["solver"].solve(-grad)
        return p + d[:n] + 1j * d[n:]

    def _newton_solver(self, lin: _Linearized) -> _Banded:
        """Factorized Newton matrix (Gauss-Newton plus the diagonal second-order terms), or the
        Gauss-Newton matrix alone where that is not positive definite."""
        ab = lin.gram.copy()
        ab[0, 0::3] += lin.h
        segments = self.layout.segments(3)
        try:
            return _Banded(ab, lin.j_c, segments)
        except np.linalg.LinAlgError:
            return _Banded(lin.gram, lin.j_c, segments)

    def gauss_newton(self, theta: np.ndarray, p: np.ndarray, iterations: int):
        """Refine ``(theta, p)`` on the whole spatial energy, Eq. 8 included.

        Each iteration: a Newton step in headings and positions together (the Gauss-Newton
        matrix plus the exact diagonal second-order terms; plain Gauss-Newton if that matrix is
        not positive definite or gives no descent), then positions re-solved for the new headings
        (:meth:`_project`), backtracking until the energy decreases.  The re-solve matters: the
        heavy Eq. 6 rows make a narrow curved valley in which bare (Gauss-)Newton steps creep.
        Returns ``(theta, p, costs)`` with the energy before and after each iteration.
        """
        tol = self.cfg.gauss_newton_tolerance
        within, r_c, lin = self.residual(theta, p, True)
        costs = [float(within + r_c @ r_c)]
        solver = None
        for _ in range(iterations):
            if lin is None:  # linearized where the last step landed, once another step is due
                _, _, lin = self.residual(theta, p, True)
            grad = lin.grad
            accepted = converged = False
            for fresh in (False, True):
                if not fresh and solver is None:
                    continue
                if fresh:
                    solver = self._newton_solver(lin)
                step = solver.solve(-grad)  # not fresh: a chord step with the last factorization
                if not (np.isfinite(step).all() and step @ grad < 0):
                    continue
                predicted = -float(step @ grad)  # decrease of r.r the quadratic model promises
                if not predicted > tol * costs[-1]:  # (a chord step's model is the last point's)
                    converged = True
                    break
                # a trust region of sorts: an edit never needs more than this in one step, and a
                # step of nearly singular directions (conflicting constraints) can be far longer
                big = max(np.abs(step[0::3]).max() / _MAX_STEP_HEADING,
                          np.abs(step[1::3] + 1j * step[2::3]).max() / _MAX_STEP_POSITION)
                alpha = min(1.0, 1.0 / big) if big > 0 else 1.0
                cache: dict = {}
                for _ in range(10):
                    th2 = theta + alpha * step[0::3]
                    p2 = self._project(th2, p + alpha * (step[1::3] + 1j * step[2::3]), cache)
                    c2 = self.cost(th2, p2)
                    if c2 < costs[-1]:
                        accepted = True
                        break
                    alpha *= 0.5
                if accepted:
                    break
            if converged or not accepted:
                break
            theta, p, lin = th2, p2, None
            costs.append(c2)
            if costs[-2] - costs[-1] <= tol * costs[-2]:
                break
            if alpha < 1.0 or costs[-2] - costs[-1] < 0.1 * predicted:
                solver = None  # the model was poor: factorize afresh at the new point
        return theta, p, costs

    def energy_per_track(self, theta: np.ndarray, p: np.ndarray) -> np.ndarray:
        g = self.layout.interior
        lp = self.layout.d2(p) - np.exp(1j * (theta - self.theta0)[g]) * self.L0p
        lt = self.layout.d2(theta) - self.L0t
        e = np.abs(lp) ** 2 + self.cfg.angle_weight * lt**2
        return self.layout.per_track_sum(e) / self.layout.sizes


# --------------------------------------------------------------------------- temporal solve


#: Joints whose speed relative to the hips measures how much a body moves (:func:`_activity`).
_ACTIVE_JOINTS = ("LeftHand", "RightHand", "LeftFoot", "RightFoot", "Head")


def _activity(tracks: Sequence[Track], layout: _Layout) -> np.ndarray | None:
    """Per link ``(n_links,)``: the fastest of hands, feet and head relative to the hips (m/s,
    as assembled; 0 on tracks without positions), or None when no track has positions."""
    if all(tr.positions is None for tr in tracks):
        return None
    ends = np.array([CANONICAL.index(j) for j in _ACTIVE_JOINTS], np.int64)
    hips = CANONICAL.index("Hips")
    return np.concatenate([np.zeros(max(tr.n_frames - 1, 0)) if tr.positions is None else
                           kernels.part_speeds(np.ascontiguousarray(tr.positions, dtype=float), ends, hips,
                                               np.ascontiguousarray(tr.times, dtype=float))
                           for tr in tracks])


class _Temporal:
    """The time warp on the concatenated axis; unknown ``d = t - t~``, ``D1 d >= lo`` at every link."""

    def __init__(self, layout: _Layout, t0: np.ndarray, con: _Constraints, cfg: EditConfig,
                 activity: np.ndarray | None = None) -> None:
        self.layout, self.cfg, self.t0 = layout, cfg, t0
        n, m = layout.n, len(layout.interior)
        # the rows of single tracks ``(rows, 3)``, frames and values: Laplacians, then the rate
        # rows ``sr_k (d_{k+1} - d_k)`` for k < n - 1 (padded; weight 0 between two tracks)
        frames, vals = layout.stencil, np.broadcast_to(np.sqrt(cfg.time_laplacian) * _D2, (m, 3))
        if activity is not None and cfg.time_activity > 0:
            sr = np.zeros(n - 1)
            sr[layout.links] = np.sqrt(cfg.time_activity) * activity / (activity + cfg.activity_speed)
            k = np.arange(n - 1)
            frames = np.concatenate([frames, np.column_stack([k, k + 1, k + 1])])
            vals = np.concatenate([vals, np.column_stack([-sr, sr, np.zeros(n - 1)])])
        #: lower band ``(3, n)`` of their normal matrix, anchor included: ``M`` without ``C^T C``
        #: (:func:`choreo.kernels.time_m`), reduced to groups in :meth:`_eqp`
        self._band = _BandGram(frames, n, 2)(vals)
        self._band[0] += cfg.time_anchor
        s = np.sqrt(cfg.eq7_time * con.weight)
        self.c = _Rows.pairs(con.gj, con.gi, s)  # s (d_i - d_j)
        self.rhs = self.c.tdot(-s * (t0[con.gi] - t0[con.gj]), n)  # rows s (d_i - d_j) = -s (t~_i - t~_j)
        links = layout.links
        self.lo = cfg.min_step - (t0[links + 1] - t0[links])  # (n_links,) <= 0 for feasible nominal times
        self._track_end = (layout.starts + layout.sizes)[layout.owner].astype(np.int64)  # one past each frame's track
        self._links, self._starts = links.astype(np.int64), layout.starts.astype(np.int64)
        c = self.c  # the problem as choreo.kernels.time_eqp and its kin take it
        self._kargs = (self._band, c.rows.astype(np.int64), c.cols.astype(np.int64), c.vals.astype(float),
                       int(c.count), self.rhs)
        self.info: dict[str, Any] = {}

    def steps(self, d: np.ndarray) -> np.ndarray:
        lk = self.layout.links
        return d[lk + 1] - d[lk]

    def _eqp(self, active: np.ndarray) -> np.ndarray:
        """Minimizer with the links in ``active`` held at their bound (eliminated: joined frames
        move together; :func:`choreo.kernels.time_eqp`).

        Joined frames form groups of consecutive frames of one track, so the reduced matrix is
        still banded (a Laplacian row spans at most three consecutive groups)."""
        d, ok = kernels.time_eqp(*self._kargs, self.lo, self._links, self._starts, np.asarray(active, np.bool_))
        if not ok:
            raise np.linalg.LinAlgError("time warp: a reduced matrix is not positive definite")
        return d

    def _multipliers(self, d: np.ndarray) -> np.ndarray:
        """``d f / d h`` per link (``h`` the increments; ``f`` the energy): the bound multipliers at a solution."""
        return kernels.time_multipliers(*self._kargs, self._links, self._track_end, d)

    def solve(self) -> np.ndarray:
        cfg = self.cfg
        if not np.any(self.rhs):
            self.info = {"time_method": "none", "time_active": 0, "time_iterations": 0}
            return self.t0.copy()
        # primal-dual active set (compiled: the unconstrained solve, then the iterations)
        d, status, held, its = kernels.time_pdas(*self._kargs, self.lo, self._links, self._starts, self._track_end,
                                                 int(cfg.time_pdas_iterations), 1e-12)
        if status < 0:
            raise np.linalg.LinAlgError("time warp: a reduced matrix is not positive definite")
        if status == 0:
            self.info = {"time_method": "unconstrained", "time_active": 0, "time_iterations": 1}
            return self.t0 + d
        if status == 1:
            self.info = {"time_method": "pdas", "time_active": int(held), "time_iterations": int(its)}
            return self.t0 + d
        return self.t0 + self._primal()

    def _primal(self) -> np.ndarray:
        """Primal active-set method from the (feasible) nominal times; every iterate is monotone."""
        d = np.zeros(self.layout.n)
        active = np.zeros(len(self.lo), bool)
        scale = max(float(np.abs(self.rhs).max()), 1e-300)
        converged = False
        it = 0
        for it in range(1, self.cfg.time_primal_iterations + 1):
            step = self._eqp(active) - d
            hs = self.steps(step)
            slack = np.maximum(self.steps(d) - self.lo, 0.0)
            block = ~active & (hs < -1e-15)
            alpha, hit = 1.0, -1
            if block.any():
                ratio = np.full(len(hs), np.inf)
                ratio[block] = slack[block] / -hs[block]
                hit = int(np.argmin(ratio))
                alpha = min(1.0, ratio[hit])
            d = d + alpha * step
            if alpha < 1.0:
                active[hit] = True
                continue
            lam = self._multipliers(d)
            if active.any() and lam[active].min() < -1e-10 * scale:
                drop = np.flatnonzero(active)[np.argmin(lam[active])]
                active[drop] = False
                continue
            converged = True
            break
        # the elimination holds active links exactly at the bound; clean rounding below it
        h = np.maximum(self.steps(d), self.lo)
        lay = self.layout
        inc = np.zeros(lay.n)
        inc[lay.links + 1] = h
        cum = np.cumsum(inc)
        d = d[lay.starts][lay.owner] + cum - cum[lay.starts][lay.owner]
        self.info = {"time_method": "primal", "time_active": int(active.sum()), "time_iterations": it,
                     "time_converged": converged}
        return d

    def energy_per_track(self, t: np.ndarray) -> np.ndarray:
        lay = self.layout
        e = lay.d2(t - self.t0) ** 2
        return lay.per_track_sum(e) / lay.sizes


# --------------------------------------------------------------------------- public API


def edit(
    tracks: Sequence[Track], interactions: Sequence[Interaction], config: EditConfig = EditConfig()
) -> EditResult:
    """Edit all characters at once so that the interactions hold (Eq. 6-8); see the module docstring.

    Returns an :class:`EditResult` (edited ground frames, warped times, energies, residuals before
    and after, interpenetrations after editing when every pair has positions).  The input tracks
    are not changed.  Raises ``ValueError`` naming the track or ``interactions[n]`` field at fault.
    """
    tracks = list(tracks)
    if not tracks:
        raise ValueError("edit: no tracks given")
    for n, tr in enumerate(tracks):
        if not isinstance(tr, Track):
            raise TypeError(f"tracks[{n}]: expected a Track, got {type(tr).__name__}")
        steps = np.diff(tr.times)
        if len(steps) and steps.min() < config.min_step - 1e-12:
            k = int(np.argmin(steps))
            raise ValueError(
                f"tracks[{n}] ({tr.name!r}).times: frame {k} to {k + 1} advances {steps[k]:.6g} s, less than "
                f"EditConfig.min_step = {config.min_step:.6g} s; times must increase by at least min_step"
            )
    layout = _Layout(np.array([t.n_frames for t in tracks], int))
    con = _constraints(tracks, interactions, layout)
    ground = np.concatenate([t.ground for t in tracks])
    t0 = np.concatenate([t.times for t in tracks])

    spatial = _Spatial(layout, ground, con, config, t0)
    before = _residuals(con, spatial.theta0, spatial.p0, np.zeros(layout.n), t0)
    theta = spatial.headings()
    p = spatial.positions(theta)
    theta, p, costs = spatial.gauss_newton(theta, p, config.gauss_newton_iterations if len(con.gi) else 0)

    temporal = _Temporal(layout, t0, con, config, _activity(tracks, layout))
    t = temporal.solve()

    after = _residuals(con, theta, p, theta - spatial.theta0, t)
    new_ground = np.stack([p.imag, p.real, wrap_angle(theta)], -1)
    offsets = np.stack([p.imag - ground[:, 0], p.real - ground[:, 1], theta - spatial.theta0], -1)
    es = spatial.energy_per_track(theta, p)
    et = temporal.energy_per_track(t)
    new_g, new_t = layout.split(new_ground), layout.split(t)

    pens = np.zeros(0, _PENETRATION)
    slide = (0.0, 0.0)
    with_positions = [n for n, tr in enumerate(tracks) if tr.positions is not None]
    if with_positions:
        # the edited poses of all tracks with positions in one array (the interpenetration test
        # reads them all at once), each track's a view of it
        sizes = [tracks[n].n_frames for n in with_positions]
        moved = np.empty((sum(sizes), len(CANONICAL), 3))
        edited: list[np.ndarray | None] = [None] * len(tracks)
        for n, a, b in zip(with_positions, np.cumsum([0] + sizes[:-1]), np.cumsum(sizes)):
            edited[n] = apply_ground_edit(tracks[n].positions, tracks[n].ground, new_g[n], out=moved[a:b])
        slide = foot_slide(tracks, edited, new_t)
        if len(with_positions) >= 2:
            pens = _penetration_table(moved, with_positions, sizes, [new_t[n] for n in with_positions], config, True)
    info = {"gauss_newton_costs": costs, "unknowns_spatial": 3 * layout.n, **temporal.info}
    return EditResult(
        ground=new_g, times=new_t, root_offsets=layout.split(offsets),
        spatial_energy=float(es.mean()), temporal_energy=float(et.mean()),
        spatial_energy_per_track=es, temporal_energy_per_track=et,
        before=before, after=after, penetrations=pens, info=info,
        foot_slide=slide[0], foot_slide_share=slide[1],
    )


#: Feet whose sliding :func:`foot_slide` measures (canonical joints: ankles and toes).
FEET: tuple[str, ...] = ("LeftFoot", "LeftToe", "RightFoot", "RightToe")
PLANTED_SPEED = 0.2  # m/s: a foot slower than this as assembled, ...
PLANTED_HEIGHT = 0.05  # m: ... and within this of its lowest in the track, is planted
SLIDING_SPEED = 0.3  # m/s: a planted foot faster than this after editing is sliding


def foot_slide(tracks: Sequence[Track], edited: Sequence[np.ndarray | None],
               times: Sequence[np.ndarray]) -> tuple[float, float]:
    """How much editing makes planted feet slide: ``(mean speed m/s, share faster than SLIDING_SPEED)``.

    A foot joint (:data:`FEET`) is planted over a frame step when, as assembled (``tracks``:
    positions and nominal times), it moves slower than :data:`PLANTED_SPEED` on the floor and is
    within :data:`PLANTED_HEIGHT` of its lowest in the track; its slide is its floor speed over
    the same step after editing (``edited`` positions ``(F, J, 3)`` per track or None, at the
    warped ``times``).  Over every planted (step, foot) of every track with positions; ``(0, 0)``
    when there are none.  The capture's own foot skate (typically a few cm/s) is included.
    """
    feet = np.array([CANONICAL.index(j) for j in FEET], np.int64)
    c = np.ascontiguousarray
    speeds = [kernels.planted_slides(c(tr.positions, dtype=float), c(tr.times, dtype=float), c(pos, dtype=float),
                                     c(t, dtype=float), feet, PLANTED_SPEED, PLANTED_HEIGHT)
              for tr, pos, t in zip(tracks, edited, times)
              if tr.positions is not None and pos is not None and tr.n_frames >= 2]
    s = np.concatenate(speeds) if speeds else np.zeros(0)
    if not len(s):
        return 0.0, 0.0
    return float(s.mean()), float((s > SLIDING_SPEED).mean())


def apply_ground_edit(positions: np.ndarray, old_ground: np.ndarray, new_ground: np.ndarray,
                      out: np.ndarray | None = None) -> np.ndarray:
    """Re-root every frame's pose from its old ground frame to its new one.

    ``positions`` ``(F, J, 3)`` world joint positions (m, Y up); ``old_ground``, ``new_ground``
    ``(F, 3)`` ``[x, z, heading]``.  Each frame's joints move rigidly on the floor by
    ``new o old^-1`` (heights unchanged).  Returns a new ``(F, J, 3)`` array, or ``out`` (a
    C-contiguous float array of that shape, not ``positions``) filled.
    """
    pos = np.asarray(positions, dtype=float)
    old, new = np.asarray(old_ground, dtype=float), np.asarray(new_ground, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 3 or old.shape != (len(pos), 3) or new.shape != (len(pos), 3):
        raise ValueError(
            "apply_ground_edit: need positions (F, J, 3) and grounds (F, 3); "
            f"got {pos.shape}, {old.shape}, {new.shape}"
        )
    if out is None:
        out = np.empty(pos.shape)
    elif out.shape != pos.shape or out.dtype != float or not out.flags.c_contiguous or np.shares_memory(out, pos):
        raise ValueError(f"apply_ground_edit: out must be a C-contiguous float array {pos.shape}, not the input")
    m = compose(from_ground(new), inverse(from_ground(old)))
    kernels.ground_edit(np.ascontiguousarray(pos), np.ascontiguousarray(m.r, dtype=complex),
                        np.ascontiguousarray(m.p, dtype=complex), out)
    return out


def resample_warped(
    values: np.ndarray, times: np.ndarray, fps: float = 30.0, *, angle_columns: Sequence[int] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """A track's per-frame ``values`` ``(F, ...)`` at warped ``times`` ``(F,)`` (s) back on a regular clock.

    The clock is every ``n / fps`` s within ``[times[0], times[-1]]``; values are interpolated
    linearly between the two neighbouring warped frames.  ``angle_columns`` index the last axis
    of columns that are angles (rad), interpolated the short way round and returned in
    ``(-pi, pi]`` (e.g. ``(2,)`` for ground frames).  Returns ``(clock (M,), values (M, ...))``.
    Not for quaternions (interpolate those with slerp).
    """
    v = np.asarray(values, dtype=float)
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) != len(v) or len(t) == 0:
        raise ValueError(f"resample_warped: need values (F, ...) and times (F,), got {v.shape} and {t.shape}")
    frames, idx, w = _clock_plan(t, fps, "resample_warped")
    clock = frames / fps
    cols = list(angle_columns)
    if cols:
        v = v.copy()
        v[..., cols] = np.unwrap(v[..., cols], axis=0)
    if len(t) == 1:
        out = np.repeat(v[:1], len(clock), axis=0)
    else:
        w = w.reshape((-1,) + (1,) * (v.ndim - 1))
        out = v[idx] * (1.0 - w) + v[idx + 1] * w
    if cols:
        out[..., cols] = wrap_angle(out[..., cols])
    return clock, out


def find_interpenetrations(
    positions: Sequence[np.ndarray | None], times: Sequence[np.ndarray], config: EditConfig = EditConfig(),
    hold: bool = True,
) -> list[Penetration]:
    """Frames of the scene clock where two characters' bodies overlap by more than the tolerance.

    ``positions`` per track ``(F, J, 3)`` world joint positions on the canonical skeleton (m) or
    None (skipped); ``times`` per track ``(F,)`` its frame times (s, warped or not).  Each track is
    resampled on the ``config.fps`` clock (as :func:`resample_warped` does, :func:`_clock_plan`).
    ``hold``: as the exported scene shows them (:mod:`choreo.scenes`), characters hold their first
    pose from the scene's first clock frame until they start and their last pose after they end
    (a knocked-down character lies where it fell), and those frames are measured too; without
    ``hold`` only the frames where both tracks run.
    For every pair and common clock frame the bodies are ``config.capsules``, and a frame's depth
    is the largest ``r_a + r_b - distance`` over capsule pairs.  Each body's capsules are
    resampled once per clock frame, and only capsule pairs that can overlap by more than
    ``config.penetration_tolerance`` are measured: boxes around single capsules and whole
    bodies prune frames and pairs (:func:`choreo.kernels.penetrations`, a compiled loop).
    Where both poses are held (before or after both runs) they are measured once for all of such a
    stretch.  A track shorter than one clock step that holds no clock frame is skipped.  Returns
    :class:`Penetration` ``(time, i, j, depth)`` sorted by time, then pair.
    """
    rows = []
    for n, pos in enumerate(positions):
        if pos is None:
            continue
        pos = np.asarray(pos, dtype=float)
        if pos.ndim != 3 or pos.shape[1:] != (len(CANONICAL), 3) or len(pos) != len(times[n]):
            raise ValueError(
                f"find_interpenetrations: positions[{n}] must be ({len(times[n])}, {len(CANONICAL)}, 3), "
                f"got {pos.shape}"
            )
        rows.append((n, pos))
    table = _penetration_table(np.concatenate([p for _, p in rows]) if rows else np.zeros((0, len(CANONICAL), 3)),
                               [n for n, _ in rows], [len(p) for _, p in rows], [times[n] for n, _ in rows],
                               config, hold)
    return [Penetration(*r) for r in table.tolist()]


#: :func:`_penetration_table`'s rows: :class:`Penetration`'s fields.
_PENETRATION = np.dtype([("time", float), ("i", np.int64), ("j", np.int64), ("depth", float)])


def _penetration_table(P: np.ndarray, tracks: Sequence[int], sizes: Sequence[int], times: Sequence[np.ndarray],
                       config: EditConfig, hold: bool) -> np.ndarray:
    """:func:`find_interpenetrations` as a :data:`_PENETRATION` array, for tracks numbered ``tracks``
    whose joint positions are consecutive blocks of ``sizes`` frames of ``P (rows, J, 3)``."""
    caps = config.capsules
    a_idx = np.array([CANONICAL.index(c[0]) for c in caps], np.int64)
    b_idx = np.array([CANONICAL.index(c[1]) for c in caps], np.int64)
    rad = np.array([c[2] for c in caps], dtype=float)
    tol = config.penetration_tolerance
    plans = [(q, *_clock_plan(t, config.fps)) for q, t in enumerate(times)]
    plans = [pl for pl in plans if len(pl[1])]
    if len(plans) < 2:
        return np.zeros(0, _PENETRATION)
    lo = min(int(pl[1][0]) for pl in plans)
    hi = max(int(pl[1][-1]) for pl in plans)
    T, M = len(plans), hi - lo + 1
    idx, w = np.zeros((T, M), np.int64), np.zeros((T, M))
    span, run = np.zeros((T, 2), np.int64), np.zeros((T, 2), np.int64)
    row0 = np.concatenate([[0], np.cumsum(sizes)])[[q for q, *_ in plans]].astype(np.int64)
    for t, (_, frames, ix, wt) in enumerate(plans):
        a, b = int(frames[0]) - lo, int(frames[-1]) - lo
        run[t] = a, b
        span[t] = (0, M - 1) if hold else (a, b)
        idx[t, a:b + 1], w[t, a:b + 1] = ix, wt
        if hold:  # held poses: the first clock frame's before, the last one's after
            idx[t, :a], w[t, :a] = ix[0], wt[0]
            idx[t, b + 1:], w[t, b + 1:] = ix[-1], wt[-1]
    f, i, j, d = kernels.penetrations(np.ascontiguousarray(P, dtype=float), row0,
                                      np.asarray(sizes, np.int64)[[q for q, *_ in plans]], idx, w, span, run,
                                      a_idx, b_idx, rad, _capsule_growth(rad, tol), float(tol))
    number = np.array([tracks[q] for q, *_ in plans], np.int64)
    out = np.empty(len(f), _PENETRATION)
    out["time"] = (f + lo) / config.fps
    out["i"], out["j"], out["depth"] = number[i], number[j], d
    return out


def _clock_plan(times: np.ndarray, fps: float, who: str = "find_interpenetrations"
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How a track with frame ``times`` ``(F,)`` goes on the ``fps`` clock (:func:`resample_warped`):
    ``(clock frame numbers (M,), frame before (M,), weight of the frame after (M,))``; the value at
    clock frame ``m`` is ``v[idx] * (1 - w) + v[idx + 1] * w`` (as
    :func:`choreo.kernels.penetrations` resamples).  ``who`` names the caller in errors."""
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) == 0:
        raise ValueError(f"{who}: need times (F,) with F >= 1, got {t.shape}")
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        raise ValueError(f"{who}: times must be strictly increasing")
    first = int(np.ceil(t[0] * fps - 1e-9))
    last = int(np.floor(t[-1] * fps + 1e-9))
    clock = np.arange(first, last + 1) / fps
    frames = np.rint(clock * fps).astype(int)
    if len(t) == 1:  # resample_warped repeats the one frame
        return frames, np.zeros(len(clock), np.int64), np.zeros(len(clock))
    idx = np.clip(np.searchsorted(t, clock, side="right") - 1, 0, len(t) - 2)
    w = np.clip((clock - t[idx]) / (t[idx + 1] - t[idx]), 0.0, 1.0)
    return frames, idx, w


#: Slack (m) added to every capsule box: covers rounding, so that no pair whose computed depth
#: exceeds the tolerance is pruned.
_BOX_SLACK = 1e-9


def _capsule_growth(rad: np.ndarray, tol: float) -> np.ndarray:
    """How far each capsule's box reaches beyond its segment: ``rad - tol / 2`` plus :data:`_BOX_SLACK`."""
    return rad - 0.5 * tol + _BOX_SLACK
