"""BVH reading and writing.

Reading happens in two stages, as in Holden's BVHView:

1. :func:`parse_bvh` reads *what the file says* -- the joint tree, each joint's channel
   names in file order, the frame time and the ``(F, C)`` table of channel values -- into a
   :class:`BVH`, checking every structural rule and naming the file and line of the first
   problem.
2. :meth:`BVH.to_motion` turns that into arrays: a :class:`~choreo.skeleton.Skeleton` and a
   :class:`~choreo.skeleton.Motion` (local rotations as quaternions, local translations).

BVH semantics used here (the common reading, shared by Blender and MotionBuilder):

* rotation channels are intrinsic Euler angles in degrees, applied in the order written:
  ``Zrotation Xrotation Yrotation`` means ``R = Rz @ Rx @ Ry``; any order and any subset
  of axes is accepted, per joint;
* position channels, on any joint, *replace* that axis of the joint's OFFSET (Bandai files
  carry 6 channels on every joint whose position values equal the offsets);
* ``End Site`` blocks become leaf joints named ``<parent>_End`` with no channels;
* a joint name is the rest of its ``ROOT``/``JOINT`` line (words joined by one space); a
  ``{`` ending that line opens the block.  A name already used gets the suffix ``_2``,
  ``_3``, ... (the first free one) and a note in :attr:`BVH.warnings`, because
  :class:`~choreo.skeleton.Skeleton` needs unique names;
* ``OFFSET`` and ``CHANNELS`` may come in either order but before the joint's children;
* text may use LF, CRLF or CR line endings and start with a UTF-8 byte-order mark; keywords
  are case-insensitive; spaces and tabs are interchangeable.

Every problem with the input raises :class:`BVHError` (a ``ValueError``) and nothing else.
Nothing is allocated from a header count (``Frames:`` is only compared with the rows that
are there), the limits below bound memory and time, and no recursion is used, so deep
nesting cannot hit Python's recursion limit.
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .rotations import qmul, qto_euler
from .skeleton import Motion, Skeleton

__all__ = ["BVH", "BVHError", "parse_bvh", "read_bvh", "format_bvh", "write_bvh", "load_motion"]

#: Limits that keep a hostile file from exhausting memory or time.  The largest file in
#: ../shared/mocap is 2.6 MB; a 256 MiB text parses within a few GB of memory.
MAX_FILE_BYTES = 256 * 1024 * 1024
MAX_JOINTS = 4096
MAX_FRAMES = 10_000_000
#: frames x joints of the arrays :meth:`BVH.to_motion` allocates (7 doubles each: 1.9 GB).
MAX_FRAME_JOINTS = 2**25
#: Largest magnitude accepted for an offset or channel value (file units or degrees):
#: keeps forward kinematics finite over any chain of MAX_JOINTS joints.
MAX_ABS_VALUE = 1e9
#: Accepted seconds per frame (1 MHz to one frame per 10,000 s).
MIN_FRAME_TIME, MAX_FRAME_TIME = 1e-6, 1e4

_CHANNEL_NAMES = {f"{a}{k}" for a in "XYZ" for k in ("position", "rotation")}
# ASCII decimal numbers only: Python's float() would also take '1_0', 'nan' or Arabic digits.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_COUNT = re.compile(r"\+?[0-9]+")
_NOT_DATA = re.compile(r"[^0-9eE+\-. \t\n]")  # anything a motion-data row cannot contain
_DATA_BYTES = b"0123456789eE+-. \t\n"
_CONTROL = re.compile(r"[\x00-\x08\x0e-\x1f\x7f]")
_FRAMES = re.compile(r"frames\s*:\s*(.*)", re.IGNORECASE)
_FRAME_TIME = re.compile(r"frame\s*time\s*:\s*(.*)", re.IGNORECASE)
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


class BVHError(ValueError):
    """A BVH file that cannot be read; names the file, the line (1-based) and what is wrong."""

    def __init__(self, path: str, line: int | None, message: str):
        self.path = str(path)
        self.line = line
        self.message = message
        where = f"{self.path}:{line}" if line else self.path
        super().__init__(f"{where}: {message}")


def _show(text: str, limit: int = 40) -> str:
    """``repr`` of ``text``, shortened for an error message."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


@dataclass(frozen=True, eq=False)
class BVH:
    """What a BVH file says.

    ``skeleton`` holds every joint and End Site in file order, offsets in file units;
    ``channels[j]`` is the tuple of channel names of joint ``j`` as written (normalized to
    ``Xposition``/``Zrotation`` spelling; empty for End Sites); ``data (F, C)`` the channel
    values (file units and degrees), columns in file order, read-only; ``frame_time`` the
    seconds per frame stated in the header; ``warnings`` what was tolerated (renamed
    duplicate joints; with ``strict=False`` a wrong ``Frames:`` count).
    """

    path: str
    skeleton: Skeleton
    channels: tuple[tuple[str, ...], ...]
    frame_time: float
    data: np.ndarray
    warnings: tuple[str, ...] = ()

    @property
    def n_frames(self) -> int:
        return int(self.data.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    def to_motion(self, fps: float | None = None) -> Motion:
        """Local rotations ``(F, J, 4)`` and translations ``(F, J, 3)`` in file units.

        Rotations are unit quaternions ``(x, y, z, w)`` in the parent joint's frame;
        translations start as the OFFSETs and position channels replace their axes.
        ``fps`` overrides the header's frame rate (for files known to state it wrongly).
        """
        sk = self.skeleton
        F, J = self.n_frames, len(sk)
        positions = np.empty((F, J, 3))
        positions[:] = sk.offsets
        rotations = np.empty((F, J, 4))
        rotations[:] = _IDENTITY
        pos_joint, pos_axis, pos_col = [], [], []
        by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
        col = 0
        for j, chans in enumerate(self.channels):
            order, rot_cols = "", []
            for c in chans:
                if c[1:] == "position":
                    pos_joint.append(j)
                    pos_axis.append("XYZ".index(c[0]))
                    pos_col.append(col)
                else:
                    order += c[0]
                    rot_cols.append(col)
                col += 1
            if order:
                joints, cols = by_order.setdefault(order, ([], []))
                joints.append(j)
                cols.append(rot_cols)
        if pos_joint:
            positions[:, pos_joint, pos_axis] = self.data[:, pos_col]
        for order, (joints, cols) in by_order.items():
            rotations[:, joints] = _euler_quaternions(order, self.data[:, np.array(cols)])
        return Motion(sk, rotations, positions, fps if fps is not None else self.fps)


def _euler_quaternions(order: str, angles_deg: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` of intrinsic rotations about ``order``'s axes, in that order.

    ``order`` is 1 to 3 of ``X``, ``Y``, ``Z`` as the channels are written (``"ZXY"``
    means ``Rz @ Rx @ Ry``); ``angles_deg (..., len(order))`` in degrees.  The product of
    the per-axis quaternions, vectorized; agrees with :func:`choreo.rotations.qfrom_euler`
    for three axes and also takes one or two.
    """
    half = np.radians(angles_deg) * 0.5
    sin, cos = np.sin(half), np.cos(half)
    q = None
    for i, axis in enumerate(order):
        e = np.zeros(angles_deg.shape[:-1] + (4,))
        e[..., "XYZ".index(axis)] = sin[..., i]
        e[..., 3] = cos[..., i]
        q = e if q is None else qmul(q, e)
    return q


# --------------------------------------------------------------------------- parsing


def _line_at(text: str, index: int) -> int:
    """1-based line of character ``index`` in newline-normalized ``text``."""
    return text.count("\n", 0, index) + 1


def _normalize_newlines(text: str) -> str:
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


def _decode(raw: bytes, path: str) -> str:
    """UTF-8 text with LF line endings, or :class:`BVHError` for anything that is not text."""
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    elif raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise BVHError(path, 1, "the file is UTF-16 text; save it as UTF-8 (or plain ASCII)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        before = _normalize_newlines(raw[: e.start].decode("utf-8"))
        line = _line_at(before, len(before))
        raise BVHError(path, line, f"byte 0x{raw[e.start]:02x} is not UTF-8 text; is this really a BVH file?") \
            from None
    if not text or text.isspace():
        what = "is empty" if not raw else "contains only whitespace"
        raise BVHError(path, None, f"the file {what}; expected a BVH file starting with HIERARCHY")
    return _normalize_newlines(text)


def _bad_number(token: str, what: str) -> str:
    """Message for a token that is not an acceptable number."""
    try:
        v = float(token)
    except ValueError:
        v = 0.0
    if not math.isfinite(v):
        return f"{what}: {_show(token)} is not a finite number (NaN or infinity)"
    return f"{what}: {_show(token)} is not a number"


def _number(token: str, path: str, line: int, what: str, own_range: bool = False) -> float:
    """The number ``token``; beyond :data:`MAX_ABS_VALUE` an error, unless the caller checks a
    tighter range of its own and says so (``own_range``)."""
    if not _NUMBER.fullmatch(token):
        raise BVHError(path, line, _bad_number(token, what))
    v = float(token)
    if own_range:
        return v
    if not abs(v) <= MAX_ABS_VALUE:
        raise BVHError(path, line, f"{what}: {_show(token)} is beyond the {MAX_ABS_VALUE:g} limit; "
                       "the file is probably corrupt")
    return v


class _Tokens:
    """Whitespace tokens of the header, read line by line from ``text``, with line numbers."""

    def __init__(self, text: str, path: str):
        self.text = text
        self.path = path
        self.pos = 0  # offset of the next unread line
        self.row = 0  # number of lines read so far
        self.buf: list[str] = []  # tokens left on line ``row``, reversed

    def _fill(self) -> bool:
        while not self.buf:
            if self.pos >= len(self.text):
                return False
            end = self.text.find("\n", self.pos)
            end = len(self.text) if end < 0 else end
            line = self.text[self.pos:end]
            self.pos = end + 1
            self.row += 1
            bad = _CONTROL.search(line)
            if bad:
                raise BVHError(self.path, self.row, f"binary data (byte 0x{ord(bad.group()):02x}) in a text "
                               "format; is this really a BVH file?")
            self.buf = line.split()
            self.buf.reverse()
        return True

    def peek(self) -> str | None:
        return self.buf[-1] if self._fill() else None

    @property
    def line(self) -> int:
        """Line of the next token (after :meth:`peek`), or of the last token read."""
        return self.row

    def last_line(self) -> int:
        """Number of the file's last line (for errors at the end of the file)."""
        return self.text.count("\n") + (0 if self.text.endswith("\n") else 1)

    def next(self, what: str) -> str:
        if not self._fill():
            raise BVHError(self.path, self.last_line(), f"the file ends where {what} was expected")
        return self.buf.pop()

    def rest_of_line(self) -> list[str]:
        out = self.buf[::-1]
        self.buf = []
        return out


class _Hierarchy:
    """Reads the HIERARCHY section with an explicit stack of open joint blocks."""

    def __init__(self, tok: _Tokens, path: str):
        self.tok = tok
        self.path = path
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float] | None] = []
        self.channels: list[tuple[str, ...]] = []
        self.is_end: list[bool] = []
        self.has_child: list[bool] = []
        self.has_channels: list[bool] = []
        self.opened_on: list[int] = []
        self.stack: list[int] = []  # open blocks, innermost last
        self.taken: set[str] = set()
        self.next_suffix: dict[str, int] = {}
        self.notes: list[str] = []

    def fail(self, line: int, message: str):
        raise BVHError(self.path, line, message)

    def read(self) -> None:
        """Everything after HIERARCHY up to and including the MOTION keyword."""
        tok = self.tok
        while True:
            t = tok.peek()
            if t is None:
                self._fail_at_end()
            line = tok.line
            tok.next("")
            up = t.upper()
            if up in ("ROOT", "JOINT"):
                self._open(up, line, tok.rest_of_line())
            elif up == "END":
                words = tok.rest_of_line()
                if not words or words[0].upper() != "SITE":
                    self.fail(line, f"expected 'End Site', found {_show(' '.join(['End'] + words))}")
                self._open("End Site", line, words[1:])
            elif t == "}":
                self._close(line)
            elif up == "OFFSET":
                self._offset(line, tok.rest_of_line())
            elif up == "CHANNELS":
                self._channels(line, tok.rest_of_line())
            elif up == "MOTION":
                self._motion(line)
                return
            elif up == "HIERARCHY":
                self.fail(line, "a second HIERARCHY section")
            elif t == "{":
                self.fail(line, "unexpected '{'; a block opens only after ROOT <name>, JOINT <name> or End Site")
            elif self.names and not self.stack:
                self.fail(line, f"expected MOTION after the ROOT block (closed), found {_show(t)}")
            else:
                self.fail(line, f"unexpected {_show(t)} in HIERARCHY; expected ROOT, JOINT, End Site, OFFSET, "
                          "CHANNELS or '}'")

    def _fail_at_end(self):
        end = self.tok.last_line()
        if self.stack:
            j = self.stack[-1]
            self.fail(end, f"the file ends inside the block of {self.names[j]} (opened on line "
                      f"{self.opened_on[j]}): a '}}' and the MOTION section are missing")
        if not self.names:
            self.fail(end, "the file ends before any ROOT joint")
        self.fail(end, "the file ends after the joint hierarchy; the MOTION section is missing")

    def _unique(self, name: str, line: int) -> str:
        if name not in self.taken:
            self.taken.add(name)
            return name
        k = self.next_suffix.get(name, 2)
        while f"{name}_{k}" in self.taken:
            k += 1
        self.next_suffix[name] = k + 1
        new = f"{name}_{k}"
        self.taken.add(new)
        self.notes.append(f"line {line}: duplicate joint name {name!r} renamed {new!r}")
        return new

    def _open(self, kind: str, line: int, words: list[str]) -> None:
        if len(self.names) >= MAX_JOINTS:
            self.fail(line, f"more than {MAX_JOINTS} joints; this is not a plausible skeleton")
        if kind == "ROOT":
            if self.names:
                self.fail(line, "a second ROOT; choreo reads one skeleton per file")
            parent = -1
        else:
            if not self.names:
                self.fail(line, f"{kind} before ROOT; a BVH hierarchy starts with 'ROOT <name>'")
            if not self.stack:
                self.fail(line, f"{kind} outside the ROOT block (its braces are already closed)")
            parent = self.stack[-1]
            if self.is_end[parent]:
                self.fail(line, f"{kind} inside an End Site; End Sites cannot have children")
        brace = bool(words) and words[-1] == "{"
        if brace:
            words = words[:-1]
        if kind == "End Site":
            if words:
                self.fail(line, f"unexpected {_show(' '.join(words))} after End Site")
            name = f"{self.names[parent]}_End"
        else:
            if not words:
                self.fail(line, f"{kind} without a name")
            if "{" in words or "}" in words:
                self.fail(line, f"a brace inside the name of {kind} {_show(' '.join(words))}")
            name = " ".join(words)
        if not brace:
            t = self.tok.next(f"'{{' to open {kind} {name}")
            if t != "{":
                self.fail(self.tok.line, f"expected '{{' to open {kind} {name}, found {_show(t)}")
        if parent >= 0:
            self.has_child[parent] = True
        self.names.append(self._unique(name, line))
        self.parents.append(parent)
        self.offsets.append(None)
        self.channels.append(())
        self.is_end.append(kind == "End Site")
        self.has_child.append(False)
        self.has_channels.append(False)
        self.opened_on.append(line)
        self.stack.append(len(self.names) - 1)

    def _close(self, line: int) -> None:
        if not self.stack:
            self.fail(line, "unbalanced braces: '}' with no open joint block")
        j = self.stack.pop()
        if self.offsets[j] is None:
            self.fail(line, f"{self.names[j]} (opened on line {self.opened_on[j]}) has no OFFSET")

    def _current(self, line: int, what: str) -> int:
        if not self.stack:
            self.fail(line, f"{what} outside any joint block")
        return self.stack[-1]

    def _offset(self, line: int, vals: list[str]) -> None:
        j = self._current(line, "OFFSET")
        name = self.names[j]
        if self.offsets[j] is not None:
            self.fail(line, f"a second OFFSET for {name}")
        if self.has_child[j]:
            self.fail(line, f"OFFSET of {name} comes after its child joints; it must come before them")
        if len(vals) != 3:
            self.fail(line, f"OFFSET of {name} needs 3 numbers, found {len(vals)}")
        self.offsets[j] = tuple(_number(v, self.path, line, f"OFFSET of {name}") for v in vals)  # type: ignore

    def _channels(self, line: int, vals: list[str]) -> None:
        j = self._current(line, "CHANNELS")
        name = self.names[j]
        if self.is_end[j]:
            self.fail(line, "CHANNELS inside an End Site; End Sites have no channels")
        if self.has_child[j]:
            self.fail(line, f"CHANNELS of {name} come after one of its child joints; they must come before")
        if self.has_channels[j]:
            self.fail(line, f"a second CHANNELS line for {name}")
        if not vals:
            self.fail(line, f"CHANNELS of {name} without a count")
        if not _COUNT.fullmatch(vals[0]) or len(vals[0]) > 6:
            self.fail(line, f"CHANNELS count {_show(vals[0])} of {name} is not a small whole number")
        n, listed = int(vals[0]), vals[1:]
        if n != len(listed):
            self.fail(line, f"CHANNELS of {name} says {n} channels but lists {len(listed)}")
        if n > 6:
            self.fail(line, f"CHANNELS of {name} lists {n} channels; a joint has at most 6")
        norm = []
        for c in listed:
            cc = c[0].upper() + c[1:].lower()
            if cc not in _CHANNEL_NAMES:
                self.fail(line, f"unknown channel {_show(c)} for {name}; expected Xposition, Yposition, "
                          "Zposition, Xrotation, Yrotation or Zrotation")
            norm.append(cc)
        if len(set(norm)) != len(norm):
            self.fail(line, f"a channel repeated in CHANNELS of {name}: {' '.join(listed)}")
        self.channels[j] = tuple(norm)
        self.has_channels[j] = True

    def _motion(self, line: int) -> None:
        if not self.names:
            self.fail(line, "MOTION before any ROOT joint; the HIERARCHY section is empty")
        if self.stack:
            j = self.stack[-1]
            self.fail(line, f"unbalanced braces: MOTION while {len(self.stack)} joint block(s) are open "
                      f"(innermost: {self.names[j]}, opened on line {self.opened_on[j]}); a '}}' is missing")
        if self.tok.rest_of_line():
            self.fail(line, "unexpected text after MOTION; 'Frames:' belongs on the next line")


def _header(tok: _Tokens, pattern: re.Pattern, label: str, path: str) -> tuple[str, int]:
    """The value after ``label`` on the next non-blank line, and that line's number."""
    if tok.peek() is None:
        raise BVHError(path, tok.last_line(), f"the file ends where '{label}' was expected")
    line = tok.line
    joined = " ".join(tok.rest_of_line())
    m = pattern.fullmatch(joined)
    if not m:
        raise BVHError(path, line, f"expected '{label} <value>', found {_show(joined)}")
    return m.group(1), line


def _row_lines(block: str, line0: int) -> list[int]:
    """File line numbers of the non-blank lines of ``block`` (which starts on ``line0``)."""
    return [line0 + i for i, text in enumerate(block.split("\n")) if text.strip()]


def _rows_one_by_one(block: str, line0: int, n_ch: int, path: str) -> np.ndarray:
    """The data table, checking row by row; raises at the first bad row."""
    rows = []
    for i, text in enumerate(block.split("\n")):
        vals = text.split()
        if not vals:
            continue
        if len(vals) != n_ch:
            raise BVHError(path, line0 + i, f"{len(vals)} values on this row, but the CHANNELS lines declare "
                           f"{n_ch}")
        for v in vals:
            if not _NUMBER.fullmatch(v):
                raise BVHError(path, line0 + i, _bad_number(v, "motion data"))
        rows.append(vals)
    return np.array(rows, dtype=np.float64).reshape(len(rows), n_ch)


def _read_rows(block: str, line0: int, n_ch: int, path: str) -> np.ndarray:
    """``(F, n_ch)`` values of the data block, every non-blank line one frame."""
    # bytes.translate deletes the allowed bytes ~6x faster than the regex scans for others
    clean = block.isascii() and not block.encode("ascii").translate(None, _DATA_BYTES)
    bad = None if clean else _NOT_DATA.search(block)
    if bad:
        i = bad.start()
        line = line0 + block.count("\n", 0, i)
        char = bad.group()
        if _CONTROL.fullmatch(char):
            raise BVHError(path, line, f"binary data (byte 0x{ord(char):02x}) in the motion data")
        if char.isspace():
            raise BVHError(path, line, f"character {char!r} in the motion data; separate values with spaces or tabs")
        start = max(block.rfind(" ", 0, i), block.rfind("\t", 0, i), block.rfind("\n", 0, i)) + 1
        token = re.match(r"[^ \t\n]*", block[start:]).group()
        raise BVHError(path, line, _bad_number(token, "motion data"))
    data = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = np.loadtxt(io.StringIO(block), dtype=np.float64, comments=None, ndmin=2)
    except ValueError:  # ragged rows or a malformed number: find which, below
        pass
    if data is None or data.shape[1] != n_ch:
        data = _rows_one_by_one(block, line0, n_ch, path)
    out_of_range = ~(np.abs(data) <= MAX_ABS_VALUE)
    if out_of_range.any():
        r, c = (int(i) for i in np.argwhere(out_of_range)[0])
        v = data[r, c]
        what = ("a number too large to represent (it overflows to infinity)" if not np.isfinite(v)
                else f"{v:g} is beyond the {MAX_ABS_VALUE:g} limit; the file is probably corrupt")
        raise BVHError(path, _row_lines(block, line0)[r], f"motion data, value {c + 1} of the row: {what}")
    return data


def parse_bvh(source: str | bytes, path: str = "<string>", strict: bool = True) -> BVH:
    """Parse BVH text (``str`` or ``bytes``); see the module docstring for the rules.

    With ``strict=False`` a ``Frames:`` count that disagrees with the number of data rows is
    not an error: every row is read and the disagreement is recorded in ``BVH.warnings``
    (some exporters count one frame too few).  Everything else is checked either way.
    Raises :class:`BVHError` naming ``path``, the line and what is wrong.
    """
    path = str(path)
    if isinstance(source, str):
        if len(source) > MAX_FILE_BYTES:
            raise BVHError(path, None, f"the text is longer than the {MAX_FILE_BYTES}-byte limit")
        try:
            raw = source.encode("utf-8")
        except UnicodeEncodeError as e:
            before = _normalize_newlines(source[: e.start])
            line = _line_at(before, len(before))
            raise BVHError(path, line, "the text contains a lone surrogate character; it is not valid text") \
                from None
    elif isinstance(source, (bytes, bytearray, memoryview)):
        raw = bytes(source)
    else:
        raise TypeError(f"parse_bvh needs str or bytes, got {type(source).__name__}")
    if len(raw) > MAX_FILE_BYTES:
        raise BVHError(path, None, f"the file is {len(raw)} bytes, more than the {MAX_FILE_BYTES}-byte limit")
    text = _decode(raw, path)
    del raw
    tok = _Tokens(text, path)

    first = tok.next("HIERARCHY")
    if first.upper() != "HIERARCHY":
        raise BVHError(path, tok.line, f"expected HIERARCHY at the start of the file, found {_show(first)}")
    h = _Hierarchy(tok, path)
    h.read()
    notes = h.notes

    frames_s, frames_line = _header(tok, _FRAMES, "Frames:", path)
    if not _COUNT.fullmatch(frames_s):
        raise BVHError(path, frames_line, f"Frames: {_show(frames_s)} is not a whole number")
    if len(frames_s) > 12 or int(frames_s) > MAX_FRAMES:
        raise BVHError(path, frames_line, f"Frames: {_show(frames_s)} is more than the {MAX_FRAMES}-frame limit")
    n_frames = int(frames_s)
    if n_frames == 0:
        raise BVHError(path, frames_line, "Frames: 0; a motion needs at least one frame")
    ft_s, ft_line = _header(tok, _FRAME_TIME, "Frame Time:", path)
    frame_time = _number(ft_s, path, ft_line, "Frame Time", own_range=True)
    if not MIN_FRAME_TIME <= frame_time <= MAX_FRAME_TIME:
        raise BVHError(path, ft_line, f"Frame Time {ft_s} must be a positive number of seconds per frame "
                       f"between {MIN_FRAME_TIME:g} and {MAX_FRAME_TIME:g} (0.0333333 is 30 fps)")

    # ---- data rows: every remaining non-blank line
    line0 = tok.row + 1
    block = text[tok.pos:]
    n_ch = sum(len(c) for c in h.channels)
    data = _read_rows(block, line0, n_ch, path)
    if data.shape[0] != n_frames:
        rows = _row_lines(block, line0)
        span = f" (lines {rows[0]}-{rows[-1]})" if rows else ""
        said = f"Frames: {n_frames} (line {frames_line}) but the file has {len(rows)} rows of motion data{span}"
        if not rows:
            raise BVHError(path, frames_line, said)
        if strict:
            raise BVHError(path, frames_line, f"{said}; 'choreo bvh info --lenient' (strict=False in "
                           "choreo.bvh) reads every row")
        notes.append(f"{said}; read all {len(rows)}")
    J = len(h.names)
    if data.shape[0] * J > MAX_FRAME_JOINTS:
        raise BVHError(path, frames_line, f"{data.shape[0]} frames x {J} joints is more than the "
                       f"{MAX_FRAME_JOINTS} joint-frames limit; split the file")
    data.setflags(write=False)
    skeleton = Skeleton(tuple(h.names), np.array(h.parents), np.array(h.offsets, dtype=float))
    return BVH(path, skeleton, tuple(h.channels), frame_time, data, tuple(notes))


def read_bvh(path: str | os.PathLike, strict: bool = True) -> BVH:
    """Read and parse a BVH file; :class:`BVHError` for anything unreadable (see :func:`parse_bvh`)."""
    p = Path(path)
    try:
        special = p.exists() and not p.is_file() and not p.is_dir()  # a pipe or a device: reading could block
    except (OSError, ValueError):
        special = False  # (open below says what is wrong)
    if special:
        raise BVHError(str(p), None, "not a regular file (a pipe or a device?); give a .bvh file")
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise BVHError(str(p), None, f"cannot read the file: {e.strerror or e}") from None
    except ValueError as e:  # e.g. a NUL character in the path
        raise BVHError(str(p), None, f"cannot read the file: {e}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise BVHError(str(p), None, f"the file is more than the {MAX_FILE_BYTES}-byte limit")
    return parse_bvh(raw, str(p), strict)


def load_motion(path: str | os.PathLike, fps: float | None = None) -> Motion:
    """Shortcut: :func:`read_bvh` then :meth:`BVH.to_motion`."""
    return read_bvh(path).to_motion(fps)


# --------------------------------------------------------------------------- writing

_MAX_INDENT = 32  # levels; deeper blocks are not indented further (keeps deep chains linear in size)


def _check_writable(motion: Motion) -> None:
    sk = motion.skeleton
    if motion.n_frames == 0:
        raise ValueError("cannot write a motion with no frames; a BVH file needs at least one")
    for what, a in (("rotations", motion.rotations), ("positions", motion.positions), ("offsets", sk.offsets)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"cannot write a motion whose {what} contain NaN or infinity")
    for j, name in enumerate(sk.names):
        words = name.split()
        if not name or " ".join(words) != name or "{" in words or "}" in words:
            raise ValueError(f"joint {j} name {name!r} would not read back from BVH: use a name without "
                             "leading, trailing, repeated or non-space whitespace and without '{' or '}' words")


def format_bvh(motion: Motion, rotation_order: str = "ZYX", decimals: int = 6) -> str:
    """BVH text for ``motion`` (file units as in ``motion``; angles in degrees).

    The root gets 6 channels (``Xposition Yposition Zposition`` then rotations in
    ``rotation_order``); other joints 3 rotation channels, plus 3 position channels where
    their translation moves away from the offset by more than ``10**-decimals``.  A leaf
    named ``<parent>_End`` that does not move is written as an End Site (its rotation moves
    no joint, so it is dropped); other leaves are written as childless JOINTs, so names
    read back unchanged.  Joints are written depth first, children in index order; a
    skeleton whose joints are not in that order reads back with the same names in that
    order.  ``ValueError`` for a motion that cannot be written faithfully.
    """
    order = rotation_order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"rotation_order must be a permutation of XYZ, got {rotation_order!r}")
    if not (isinstance(decimals, int) and 1 <= decimals <= 15):
        raise ValueError(f"decimals must be a whole number from 1 to 15, got {decimals!r}")
    _check_writable(motion)
    sk = motion.skeleton
    J = len(sk)
    leaves = sk.leaves
    moving = np.any(np.abs(motion.positions - sk.offsets) > 10.0 ** (-decimals), axis=(0, 2))
    end_site = np.array([j > 0 and leaves[j] and not moving[j]
                         and sk.names[j] == f"{sk.names[sk.parents[j]]}_End" for j in range(J)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns on gimbal lock; the angles still compose exactly
        euler = qto_euler(order, motion.rotations)  # (F, J, 3) degrees

    rot_names = " ".join(f"{a}rotation" for a in order)
    out = ["HIERARCHY"]
    cols: list[np.ndarray] = []
    children: list[list[int]] = [[] for _ in range(J)]
    for j in range(1, J):
        children[sk.parents[j]].append(j)
    fmt = f"{{:.{decimals}f}}"

    # Iterative depth-first walk (no recursion), closing braces pushed as strings.
    todo: list[tuple[int, int] | str] = [(0, 0)]
    while todo:
        item = todo.pop()
        if isinstance(item, str):
            out.append(item)
            continue
        j, depth = item
        ind = "  " * min(depth, _MAX_INDENT)
        if j == 0:
            out.append(f"ROOT {sk.names[0]}")
        elif end_site[j]:
            out.append(f"{ind}End Site")
        else:
            out.append(f"{ind}JOINT {sk.names[j]}")
        out.append(f"{ind}{{")
        out.append(f"{ind}  OFFSET {' '.join(fmt.format(v) for v in sk.offsets[j])}")
        if not end_site[j]:
            if j == 0 or moving[j]:
                out.append(f"{ind}  CHANNELS 6 Xposition Yposition Zposition {rot_names}")
                cols.append(motion.positions[:, j])
            else:
                out.append(f"{ind}  CHANNELS 3 {rot_names}")
            cols.append(euler[:, j])
        todo.append(f"{ind}}}")
        for c in reversed(children[j]):
            todo.append((c, depth + 1))
    table = np.concatenate(cols, axis=1)
    out.append("MOTION")
    out.append(f"Frames: {motion.n_frames}")
    out.append(f"Frame Time: {1.0 / motion.fps:.10g}")
    row = " ".join([f"%.{decimals}f"] * table.shape[1])
    body = "\n".join(row % tuple(r) for r in table.tolist())
    return "\n".join(out) + "\n" + body + "\n"


def write_bvh(path: str | os.PathLike, motion: Motion, rotation_order: str = "ZYX", decimals: int = 6) -> Path:
    """Write ``motion`` as BVH (see :func:`format_bvh`) to ``path`` atomically (temporary file, then rename)."""
    p = Path(path)
    text = format_bvh(motion, rotation_order, decimals)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text, encoding="utf-8", newline="\n")
    os.replace(tmp, p)
    return p
